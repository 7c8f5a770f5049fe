//! Conversions between the crate's nalgebra types and rapier's glam types. rapier 0.36 speaks
//! glam (`glamx`) in its API; nothing of it leaks out of the engine module.

use nalgebra::{Isometry3, Matrix3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::math::{Matrix as GMat, Pose as GPose, Rotation as GQuat, Vector as GVec};

/// nalgebra vector -> glam vector.
pub(crate) fn vec_to_g(v: &Vector3<f64>) -> GVec {
    GVec::new(v.x, v.y, v.z)
}

/// glam vector -> nalgebra vector.
pub(crate) fn vec_from_g(v: GVec) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// nalgebra unit quaternion -> glam quaternion.
pub(crate) fn quat_to_g(q: &UnitQuaternion<f64>) -> GQuat {
    GQuat::from_xyzw(q.i, q.j, q.k, q.w)
}

/// glam quaternion -> nalgebra unit quaternion (renormalised: glam does not enforce it).
pub(crate) fn quat_from_g(q: GQuat) -> UnitQuaternion<f64> {
    UnitQuaternion::new_normalize(Quaternion::new(q.w, q.x, q.y, q.z))
}

/// nalgebra isometry -> glam pose.
pub(crate) fn iso_to_g(p: &Isometry3<f64>) -> GPose {
    GPose::from_parts(vec_to_g(&p.translation.vector), quat_to_g(&p.rotation))
}

/// glam pose -> nalgebra isometry.
pub(crate) fn iso_from_g(p: &GPose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(vec_from_g(p.translation)),
        quat_from_g(p.rotation),
    )
}

/// nalgebra 3x3 matrix -> glam matrix (column major on both sides).
pub(crate) fn mat_to_g(m: &Matrix3<f64>) -> GMat {
    GMat::from_cols(
        vec_to_g(&m.column(0).into_owned()),
        vec_to_g(&m.column(1).into_owned()),
        vec_to_g(&m.column(2).into_owned()),
    )
}
