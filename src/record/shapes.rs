//! Static drawing geometry of the bicycle and the colour palette of the recording.
//!
//! Everything here is plain data in each body's local frame (see
//! [`crate::bicycle::geometry`]): the recorder logs it once, as static child entities of the
//! bodies, and moves it with one `Transform3D` per body and sample. Nothing here knows about
//! Rerun so it can be tested on its own.

use crate::bicycle::geometry::FrameGeometry;
use crate::bicycle::{Bicycle, Body};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// An RGBA colour, unmultiplied alpha.
pub type Rgba = [u8; 4];

/// Smallest wheel radius drawn, m: a skate (radius 0, legal for the analytic models) still gets
/// a visible disc instead of a degenerate circle.
const MIN_DRAWN_RADIUS: f64 = 0.02;

/// Colour of a series or ghost by its source, the same in every plot and in the 3D view.
///
/// The engine is near-white because the viewer's default theme is dark; the analytic models
/// get well-separated hues. Any other source gets a deterministic colour from a hash of its
/// name, so reruns of the same comparison always look the same.
pub fn source_colour(source: &str) -> [u8; 3] {
    match source.to_ascii_lowercase().as_str() {
        "engine" | "rapier" => [235, 235, 235],
        "huang" => [255, 127, 14],
        // The other reading of Huang's I_xx: same family, a clearly different hue.
        "huang_as_published" => [230, 70, 190],
        "astrom" | "åström" | "aström" => [31, 160, 255],
        "whipple" | "linear" | "benchmark" => [44, 200, 60],
        // The exact nonlinear reference: a deep red, far from every small-angle model's hue.
        "whipple_nonlinear" => [214, 39, 40],
        "carvallo" => [255, 152, 150],
        "reference" | "meijaard" => [190, 110, 255],
        "residual" => [255, 215, 0],
        other => hashed_colour(other),
    }
}

/// A bright, saturated colour from a 32-bit FNV-1a hash of `name`.
fn hashed_colour(name: &str) -> [u8; 3] {
    let mut h: u32 = 0x811c_9dc5;
    for b in name.bytes() {
        h ^= u32::from(b);
        h = h.wrapping_mul(0x0100_0193);
    }
    // Golden-ratio steps spread consecutive hashes over the hue circle.
    let hue = (f64::from(h) / f64::from(u32::MAX) * 360.0 + 17.0) % 360.0;
    hsv_to_rgb(hue, 0.65, 0.95)
}

/// HSV (hue in degrees, saturation and value in 0..=1) to 8-bit RGB.
fn hsv_to_rgb(h: f64, s: f64, v: f64) -> [u8; 3] {
    let c = v * s;
    let hp = (h.rem_euclid(360.0)) / 60.0;
    let x = c * (1.0 - (hp % 2.0 - 1.0).abs());
    let (r, g, b) = match hp as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    let to8 = |f: f64| ((f + m).clamp(0.0, 1.0) * 255.0).round() as u8;
    [to8(r), to8(g), to8(b)]
}

/// Adds an alpha channel.
pub fn with_alpha(rgb: [u8; 3], alpha: u8) -> Rgba {
    [rgb[0], rgb[1], rgb[2], alpha]
}

/// An ellipsoid: centre, semi-axes and orientation, in a body's local frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipsoid {
    /// Centre, m.
    pub centre: [f32; 3],
    /// Semi-axes along the ellipsoid's own x, y, z, m.
    pub half_sizes: [f32; 3],
    /// Orientation, quaternion x, y, z, w.
    pub rotation_xyzw: [f32; 4],
}

/// Drawing geometry of the whole bicycle, each part in its body's local frame.
#[derive(Debug, Clone, PartialEq)]
pub struct BikeShapes {
    /// Rear frame tubes (rear frame coordinates: origin at the rear hub).
    pub rear_frame: Vec<Vec<[f32; 3]>>,
    /// Equivalent-inertia ellipsoid of the rear body (frame with rider), rear frame coordinates.
    pub rider: Ellipsoid,
    /// Rear body mass centre, rear frame coordinates.
    pub rear_body_com: [f32; 3],
    /// Steer axis as an arrow (origin on the ground, vector upward), rear frame coordinates.
    pub steer_axis: ([f32; 3], [f32; 3]),
    /// Fork, head tube and handlebar (front frame coordinates: origin at the front hub).
    pub front_frame: Vec<Vec<[f32; 3]>>,
    /// Front assembly mass centre, front frame coordinates.
    pub front_assembly_com: [f32; 3],
    /// Rear wheel: rim then spokes (wheel coordinates: origin at the hub, axle along y).
    pub rear_wheel: Vec<Vec<[f32; 3]>>,
    /// Front wheel: rim then spokes.
    pub front_wheel: Vec<Vec<[f32; 3]>>,
    /// Radius of the frame tubes' lines, m, scaled with the wheelbase.
    pub tube_radius: f32,
}

fn f32x3(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

impl BikeShapes {
    /// Shapes sized from the bicycle's parameters: wheel radii, wheelbase, trail, steer axis
    /// tilt, body mass centres and the rear body's inertia.
    ///
    /// Works for any finite parameters (zero radius, vertical or tilted axis, odd mass
    /// centres): the frame is a stylised diamond through points the parameters fix (hubs,
    /// steer axis, rear body mass centre), not a real frame's tubes.
    pub fn of(bicycle: &Bicycle) -> Self {
        let geo = FrameGeometry::of(bicycle);
        let rr = geo.rear_radius.abs().max(MIN_DRAWN_RADIUS);
        let rf = geo.front_radius.abs().max(MIN_DRAWN_RADIUS);
        let scale = finite_or(bicycle.wheelbase.abs(), 1.0).clamp(0.2, 10.0);

        // A point of the steer axis at height `h` above the ground, in rear frame coordinates.
        // The axis is never horizontal for |lambda| < pi/2; guard anyway so odd input only
        // gives an odd drawing, never a NaN.
        let axis = geo.steer_axis;
        let axis_z = if axis.z.abs() > 0.05 {
            axis.z
        } else {
            0.05_f64.copysign(axis.z)
        };
        let ground_point = geo.steer_axis_point;
        let on_axis = |h: f64| ground_point + axis * (h / axis_z);

        let head_bottom_h = (2.0 * rf).max(rr + rf) + 0.08 * scale;
        let head_top_h = head_bottom_h + 0.2 * scale;
        let head_bottom = on_axis(head_bottom_h);
        let head_top = on_axis(head_top_h);

        let com_b = finite_vec(
            geo.rear_body_com,
            Vector3::new(0.3 * scale, 0.0, 0.6 * scale),
        );
        // Bottom bracket a little ahead of the rear hub and below it; the seat under the rear
        // body's mass centre (the rider sits there).
        let bb = Vector3::new(0.4 * scale, 0.0, -0.1 * rr);
        let seat = Vector3::new(
            com_b.x - 0.1 * scale,
            0.0,
            com_b.z.min(head_top.z + 0.3) - 0.15,
        );
        let hub = Vector3::zeros();
        let rear_frame = vec![
            // Chain stay, seat tube, seat stay: the rear triangle.
            vec![f32x3(&hub), f32x3(&bb), f32x3(&seat), f32x3(&hub)],
            // Top tube and down tube to the head tube, and the head tube itself.
            vec![
                f32x3(&seat),
                f32x3(&head_top),
                f32x3(&head_bottom),
                f32x3(&bb),
            ],
        ];

        // Fork and handlebar in front frame coordinates (origin at the front hub).
        let front_hub = geo.front_hub;
        let to_front = |p: Vector3<f64>| f32x3(&(p - front_hub));
        let bar_top = on_axis(head_top_h + 0.08 * scale);
        let bar_half = 0.25 * scale.min(1.5);
        let stem_back = axis.cross(&Vector3::y()).normalize() * (0.08 * scale);
        let bar_centre = bar_top + stem_back;
        let front_frame = vec![
            vec![
                to_front(front_hub),
                to_front(head_bottom),
                to_front(bar_top),
                to_front(bar_centre),
            ],
            vec![
                to_front(bar_centre + Vector3::new(-0.05, bar_half, 0.0)),
                to_front(bar_centre + Vector3::new(0.0, bar_half * 0.8, 0.0)),
                to_front(bar_centre + Vector3::new(0.0, -bar_half * 0.8, 0.0)),
                to_front(bar_centre + Vector3::new(-0.05, -bar_half, 0.0)),
            ],
        ];
        let com_h = finite_vec(geo.front_assembly_com, Vector3::zeros());

        let arrow_origin = on_axis(0.0);
        let arrow_vector = on_axis(head_top_h + 0.3 * scale) - arrow_origin;

        BikeShapes {
            rear_frame,
            rider: inertia_ellipsoid(&bicycle.rear_body, com_b),
            rear_body_com: f32x3(&com_b),
            steer_axis: (f32x3(&arrow_origin), f32x3(&arrow_vector)),
            front_frame,
            front_assembly_com: f32x3(&com_h),
            rear_wheel: wheel(rr),
            front_wheel: wheel(rf),
            tube_radius: (0.012 * scale) as f32,
        }
    }
}

fn finite_or(x: f64, fallback: f64) -> f64 {
    if x.is_finite() {
        x
    } else {
        fallback
    }
}

fn finite_vec(v: Vector3<f64>, fallback: Vector3<f64>) -> Vector3<f64> {
    if v.iter().all(|c| c.is_finite()) {
        v
    } else {
        fallback
    }
}

/// A wheel of radius `r` in its own frame (axle along y): the rim as a closed circle in the x-z
/// plane, then three diameters as spokes so the engine's wheel spin is visible.
pub fn wheel(r: f64) -> Vec<Vec<[f32; 3]>> {
    const N: usize = 48;
    let rim: Vec<[f32; 3]> = (0..=N)
        .map(|i| {
            let a = i as f64 / N as f64 * std::f64::consts::TAU;
            [(r * a.cos()) as f32, 0.0, (r * a.sin()) as f32]
        })
        .collect();
    let mut strips = vec![rim];
    for k in 0..3 {
        let a = k as f64 * std::f64::consts::PI / 3.0;
        let (c, s) = ((r * a.cos()) as f32, (r * a.sin()) as f32);
        strips.push(vec![[c, 0.0, s], [-c, 0.0, -s]]);
    }
    strips
}

/// The uniform solid ellipsoid with the same mass and inertia as `body` (about its mass centre
/// `centre`, rear frame coordinates): a rider-and-frame blob whose size and lean follow the
/// parameters. For a uniform ellipsoid of mass m and semi-axes a, b, c, I_x = m (b^2 + c^2) / 5
/// and so on, hence a^2 = 5 (I_y + I_z - I_x) / (2 m) along each principal axis.
///
/// Inertias that no ellipsoid has (a principal moment above the sum of the other two, zero or
/// negative mass) fall back to a sphere of water of the body's mass, so any input still draws.
pub fn inertia_ellipsoid(body: &Body, centre: Vector3<f64>) -> Ellipsoid {
    // Benchmark axes (x fwd, y right, z down) to world axes (x fwd, y left, z up): I_xz
    // changes sign, the diagonal does not.
    let inertia = Matrix3::new(
        body.ixx, 0.0, -body.ixz, 0.0, body.iyy, 0.0, -body.ixz, 0.0, body.izz,
    );
    let sphere = || {
        let m = finite_or(body.mass, 1.0).clamp(1.0, 1000.0);
        let r = (3.0 * m / (4.0 * std::f64::consts::PI * 1000.0)).cbrt() as f32;
        Ellipsoid {
            centre: f32x3(&centre),
            half_sizes: [r, r, r],
            rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
        }
    };
    if !(body.mass.is_finite() && body.mass > 0.0) || inertia.iter().any(|x| !x.is_finite()) {
        return sphere();
    }
    let eig = inertia.symmetric_eigen();
    let l = eig.eigenvalues;
    let k = 5.0 / (2.0 * body.mass);
    let sq = [
        k * (l[1] + l[2] - l[0]),
        k * (l[0] + l[2] - l[1]),
        k * (l[0] + l[1] - l[2]),
    ];
    if sq.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
        return sphere();
    }
    // Thin directions would vanish on screen; 3 cm is still clearly a slab.
    let half = sq.map(|s| s.sqrt().clamp(0.03, 5.0) as f32);
    let mut axes = eig.eigenvectors;
    if axes.determinant() < 0.0 {
        axes.column_mut(2).neg_mut();
    }
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(axes));
    let q = rot.coords;
    Ellipsoid {
        centre: f32x3(&centre),
        half_sizes: half,
        rotation_xyzw: [q.x as f32, q.y as f32, q.z as f32, q.w as f32],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bicycle::presets;

    #[test]
    fn benchmark_rider_is_person_sized_and_upright() {
        let b = presets::benchmark();
        let s = BikeShapes::of(&b);
        let mut h = s.rider.half_sizes;
        h.sort_by(|a, b| a.total_cmp(b));
        // Tallest semi-axis 0.6..0.8 m (a seated rider with the frame), thinnest 0.1..0.25 m.
        assert!(h[2] > 0.6 && h[2] < 0.8, "{h:?}");
        assert!(h[0] > 0.1 && h[0] < 0.25, "{h:?}");
        // Mass centre 0.9 m above the ground is 0.6 m above the rear hub.
        assert!((s.rear_body_com[2] - 0.6).abs() < 1e-6);
    }

    #[test]
    fn wheels_have_the_parameter_radii() {
        let b = presets::benchmark();
        let s = BikeShapes::of(&b);
        let r = |w: &Vec<Vec<[f32; 3]>>| {
            let p = w[0][5];
            (p[0] * p[0] + p[2] * p[2]).sqrt()
        };
        assert!((r(&s.rear_wheel) - 0.3).abs() < 1e-6);
        assert!((r(&s.front_wheel) - 0.35).abs() < 1e-6);
    }

    #[test]
    fn odd_parameters_still_draw_finite_shapes() {
        let mut b = presets::benchmark();
        b.rear_wheel.radius = 0.0;
        b.rear_body.mass = -1.0;
        b.rear_body.ixx = f64::NAN;
        b.steer_axis_tilt = std::f64::consts::FRAC_PI_2;
        let s = BikeShapes::of(&b);
        let all = s
            .rear_frame
            .iter()
            .chain(&s.front_frame)
            .chain(&s.rear_wheel)
            .flatten();
        assert!(all.flatten().all(|x| x.is_finite()));
        assert!(s.rider.half_sizes.iter().all(|x| x.is_finite() && *x > 0.0));
    }

    #[test]
    fn palette_is_fixed_for_known_sources_and_deterministic_otherwise() {
        assert_eq!(source_colour("engine"), [235, 235, 235]);
        assert_ne!(source_colour("huang"), source_colour("astrom"));
        assert_eq!(source_colour("my-model"), source_colour("my-model"));
        assert_ne!(source_colour("my-model"), source_colour("other-model"));
    }
}
