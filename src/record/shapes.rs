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
        // The wheels (the contact plots' sources): a teal and an amber, far apart (their
        // hashed colours were two near-identical pinks).
        "rear" => [0, 190, 180],
        "front" => [255, 170, 60],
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

/// Smallest [`colour_distance`] between two lines of one plot. The hashed colours of two
/// names can be near twins (`eq18` and `eq19` differ by 3 in red, distance 5); Åström's blue
/// and the steer command's slate blue, at 108, are about the closest pair that still tells
/// apart on the viewer's dark theme.
pub const MIN_COLOUR_DISTANCE: f64 = 90.0;

/// How different two colours look: the "redmean" weighted RGB distance (a cheap stand-in for
/// a perceptual one: green counts most, red and blue by how red the pair is). 0 for equal
/// colours, about 765 for black against white.
pub fn colour_distance(a: [u8; 3], b: [u8; 3]) -> f64 {
    let [ar, ag, ab] = a.map(f64::from);
    let [br, bg, bb] = b.map(f64::from);
    let r = 0.5 * (ar + br);
    let (dr, dg, db) = (ar - br, ag - bg, ab - bb);
    ((2.0 + r / 256.0) * dr * dr + 4.0 * dg * dg + (2.0 + (255.0 - r) / 256.0) * db * db).sqrt()
}

/// Colours for the lines of one plot, from their sources' colours (`bases`, in drawing
/// order), each at least [`MIN_COLOUR_DISTANCE`] from those before it: a line keeps its
/// source's colour when it can, so a colour still names a model; otherwise (a second line of
/// the same source, or two sources whose colours look alike) it gets a shade of it (darker for
/// a light colour such as the engine's near-white, lighter otherwise), and only past three
/// shades another hue.
pub fn distinct_shades(bases: &[[u8; 3]]) -> Vec<[u8; 3]> {
    let mut out: Vec<[u8; 3]> = Vec::with_capacity(bases.len());
    for &base in bases {
        // Golden-angle hue steps do not come back round; the search is bounded, so a plot of
        // hundreds of one source's lines still ends (with the most distinct colour found).
        let candidates = (0..64u32).map(|k| match k {
            0..=3 => shade(base, k),
            _ => rotate_hue(base, 137.5 * f64::from(k - 3)),
        });
        let nearest = |c: [u8; 3]| {
            out.iter()
                .map(|o| colour_distance(c, *o))
                .fold(f64::INFINITY, f64::min)
        };
        let mut best = (base, f64::NEG_INFINITY);
        for c in candidates {
            let d = nearest(c);
            if d >= MIN_COLOUR_DISTANCE {
                best = (c, d);
                break;
            }
            if d > best.1 {
                best = (c, d);
            }
        }
        out.push(best.0);
    }
    out
}

/// The `k`-th shade of `rgb` (k = 0 is `rgb`): mixed `0.3 k` of the way towards black when
/// `rgb` is light (Rec. 601 luma above 150), towards white otherwise.
pub fn shade(rgb: [u8; 3], k: u32) -> [u8; 3] {
    let luma = 0.299 * f64::from(rgb[0]) + 0.587 * f64::from(rgb[1]) + 0.114 * f64::from(rgb[2]);
    let target = if luma > 150.0 { 0.0 } else { 255.0 };
    let t = (0.3 * f64::from(k)).min(0.9);
    rgb.map(|c| (f64::from(c) + (target - f64::from(c)) * t).round() as u8)
}

/// `rgb` with its hue turned by `degrees`, its saturation raised to 0.4 and its value to 0.5
/// at least, so that a turned grey or a near-black shows a hue.
fn rotate_hue(rgb: [u8; 3], degrees: f64) -> [u8; 3] {
    let [r, g, b] = rgb.map(|c| f64::from(c) / 255.0);
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let d = max - min;
    let h = if d <= 0.0 {
        0.0
    } else if max == r {
        60.0 * ((g - b) / d).rem_euclid(6.0)
    } else if max == g {
        60.0 * ((b - r) / d + 2.0)
    } else {
        60.0 * ((r - g) / d + 4.0)
    };
    let s = if max > 0.0 { (d / max).max(0.4) } else { 0.4 };
    hsv_to_rgb(h + degrees, s, max.max(0.5))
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

    #[test]
    fn lines_of_one_plot_get_colours_far_apart() {
        let engine = source_colour("engine");
        let huang = source_colour("huang");
        let astrom = source_colour("astrom");
        // Colours far apart already stay as they are.
        assert_eq!(
            distinct_shades(&[engine, huang, astrom]),
            vec![engine, huang, astrom]
        );
        // A second line of a source gets a shade of it: darker for the light engine, lighter
        // for the darker blue.
        let got = distinct_shades(&[engine, engine, astrom, astrom]);
        assert_eq!(got[0], engine);
        assert_eq!(got[1], shade(engine, 1));
        assert!(got[1].iter().zip(engine).all(|(s, e)| *s < e), "{got:?}");
        assert_eq!(got[3], shade(astrom, 1));
        assert!(got[3].iter().zip(astrom).all(|(s, a)| *s >= a), "{got:?}");
        // Near twins (the hashed `eq18` and `eq19`) are told apart too.
        let got = distinct_shades(&[[242, 242, 85], [239, 242, 85]]);
        assert!(
            colour_distance(got[0], got[1]) >= MIN_COLOUR_DISTANCE,
            "{got:?}"
        );
        // Many lines of one source: all pairwise apart while the shades and hues last, and a
        // plot of a hundred still ends.
        for base in [engine, huang, astrom, [0, 0, 0]] {
            let got = distinct_shades(&[base; 6]);
            for i in 0..6 {
                for j in 0..i {
                    let d = colour_distance(got[i], got[j]);
                    assert!(
                        d >= MIN_COLOUR_DISTANCE,
                        "{base:?}: {got:?} ({i}, {j}: {d})"
                    );
                }
            }
        }
        assert_eq!(distinct_shades(&[huang; 100]).len(), 100);
    }

    #[test]
    fn colour_distance_is_zero_for_equal_colours_and_largest_for_black_on_white() {
        assert_eq!(colour_distance([10, 20, 30], [10, 20, 30]), 0.0);
        let bw = colour_distance([0, 0, 0], [255, 255, 255]);
        assert!((bw - 765.0).abs() < 1.0, "{bw}");
        assert!(
            colour_distance([255, 0, 0], [0, 255, 0]) > colour_distance([255, 0, 0], [200, 0, 0])
        );
    }
}
