//! Wheel-ground contact: the exact contact point of a knife-edge or toroidal tyre on the flat
//! ground, and the rapier hook that puts the solver's contact there.
//!
//! Why a hook: rapier's narrow phase gives a wheel of any width several contact points with
//! one side duplicated, which biases the lean (a feasibility study measured a weave speed of
//! about 4.0 m/s instead of 4.29 with a 2 mm cylinder). The collider of each wheel is therefore
//! only a *detector* (a ball of the wheel's radius about the hub: one contact point, always at
//! least as deep as the real tyre, so the pair is never missed), and
//! [`TyreHook::modify_solver_contacts`] moves every solver contact to the exact lowest point of
//! the tyre, with the exact separation, before the solver sees it.

use super::convert::{vec_from_g, vec_to_g};
use crate::bicycle::geometry::rim_lowest_point;
use nalgebra::{Point3, Vector3};
use rapier3d_f64::geometry::ColliderHandle;
use rapier3d_f64::pipeline::{ContactModificationContext, PhysicsHooks};

/// Shape of a tyre: outer radius r (hub to the ground when upright) and crown radius rho (radius
/// of the tyre's cross-section; 0 = knife edge). The tyre is the torus swept by a circle of
/// radius rho whose centre runs on a circle of radius r - rho about the hub, in the wheel plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Tyre {
    /// Outer radius r, m.
    pub radius: f64,
    /// Crown radius rho, m, 0 <= rho < r.
    pub crown: f64,
}

impl Tyre {
    /// Lowest point of the tyre (world frame, z up) for a hub position and unit axle direction.
    ///
    /// The lowest point of a torus lies below the lowest point of its centre circle: that
    /// point is `rim_lowest_point(hub, axle, r - rho)` and the tyre surface is rho below it
    /// (the ground normal is vertical). With rho = 0 this is the knife-edge rim point.
    pub fn lowest_point(&self, hub: &Point3<f64>, axle: &Vector3<f64>) -> Point3<f64> {
        let centre = rim_lowest_point(hub, axle, self.radius - self.crown);
        centre - Vector3::z() * self.crown
    }
}

/// The tyre of one wheel collider.
#[derive(Debug, Clone, Copy)]
pub(crate) struct WheelContact {
    /// The wheel's detector collider.
    pub collider: ColliderHandle,
    /// Its tyre.
    pub tyre: Tyre,
}

/// Physics hook that replaces the narrow phase's wheel-ground contact points by the exact tyre
/// contact (see the module documentation).
pub(crate) struct TyreHook {
    /// The two wheels.
    pub wheels: [WheelContact; 2],
    /// Coulomb friction coefficient of the tyre on the ground.
    pub friction: f64,
}

impl PhysicsHooks for TyreHook {
    fn modify_solver_contacts(&self, context: &mut ContactModificationContext) {
        // Which collider is the wheel decides the normal's direction: rapier's manifold normal
        // points out of collider 1.
        let (wheel_is_first, wheel) = match self
            .wheels
            .iter()
            .find(|w| w.collider == context.collider1 || w.collider == context.collider2)
        {
            Some(w) => (w.collider == context.collider1, *w),
            None => return,
        };
        let body = if wheel_is_first {
            context.rigid_body1
        } else {
            context.rigid_body2
        };
        let Some(pose) = body
            .and_then(|h| context.bodies.get(h))
            .map(|rb| *rb.position())
        else {
            return;
        };
        // The wheel body's origin is its hub and its local y axis its axle.
        let hub = Point3::from(vec_from_g(pose.translation));
        let axle = vec_from_g(pose.rotation * rapier3d_f64::math::Vector::Y);
        let p = wheel.tyre.lowest_point(&hub, &axle);
        let ground = Point3::new(p.x, p.y, 0.0);
        let Some(rigid) = context.rigid_mut() else {
            return;
        };
        let up = Vector3::z();
        *rigid.normal = vec_to_g(&if wheel_is_first { -up } else { up });
        *rigid.friction = self.friction;
        *rigid.restitution = 0.0;
        for c in rigid.solver_contacts.iter_mut() {
            let (a1, a2) = if wheel_is_first {
                (p, ground)
            } else {
                (ground, p)
            };
            c.anchor1 = vec_to_g(&a1.coords);
            c.anchor2 = vec_to_g(&a2.coords);
            // Separation along the normal, negative = penetration: the tyre point's height.
            c.dist = p.z;
        }
        // Every solver contact now sits at the same point: keep one. Duplicates would only
        // split the same impulse (and cost solver time).
        rigid.solver_contacts.truncate(1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torus_lowest_point_is_r_below_an_upright_hub_and_knife_edge_matches_the_rim() {
        let hub = Point3::new(0.3, -0.2, 0.35);
        let t = Tyre {
            radius: 0.35,
            crown: 0.03,
        };
        let p = t.lowest_point(&hub, &Vector3::y());
        assert!((p - Point3::new(0.3, -0.2, 0.0)).norm() < 1e-15);
        // Leaned by phi: the tube centre is (r - rho) cos(phi) below the hub, the tyre rho more.
        let phi: f64 = 0.4;
        let axle = Vector3::new(0.0, phi.cos(), phi.sin());
        let p = t.lowest_point(&hub, &axle);
        assert!((hub.z - p.z - ((0.35 - 0.03) * phi.cos() + 0.03)).abs() < 1e-15);
        let knife = Tyre {
            radius: 0.35,
            crown: 0.0,
        };
        assert_eq!(
            knife.lowest_point(&hub, &axle),
            rim_lowest_point(&hub, &axle, 0.35)
        );
    }
}
