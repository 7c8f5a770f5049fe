//! bikecheck: cross-checks analytic bicycle-balance models against a rigid-body engine.
//!
//! Data flows one way: [`scene`] -> [`bicycle`] parameters -> models ([`analytic`],
//! [`engine`]) -> time series -> [`compare`] -> report and trace ([`record`]).
#![warn(missing_docs)]

pub mod bicycle;
pub mod trace;
pub mod analytic;
pub mod engine;
