//! The one primitive the simulator casts rays at: a vertical prism, a 2-D footprint (a rotated
//! rectangle or a circle) extruded between two heights. Every shape of a world compiles to one
//! or more of these (a table is a thin top and four legs).
//!
//! A ray through a prism is the intersection of two intervals of its parameter: where its
//! horizontal part is inside the footprint and where its height is between the prism's floor
//! and ceiling. The footprint tests here give the first interval.

use glam::Vec2;

/// An axis-aligned rectangle on the floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Aabb {
    pub min: Vec2,
    pub max: Vec2,
}

impl Aabb {
    pub fn around(points: &[Vec2]) -> Self {
        let mut min = Vec2::splat(f32::INFINITY);
        let mut max = Vec2::splat(f32::NEG_INFINITY);
        for &p in points {
            min = min.min(p);
            max = max.max(p);
        }
        Self { min, max }
    }

    pub fn grown(self, margin: f32) -> Self {
        Self {
            min: self.min - Vec2::splat(margin),
            max: self.max + Vec2::splat(margin),
        }
    }
}

/// The outline of a prism seen from above.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Footprint {
    /// A rectangle of half-size `half` along its own axes; `axis` is its unit x axis.
    Rect {
        centre: Vec2,
        axis: Vec2,
        half: Vec2,
    },
    /// A disc.
    Circle { centre: Vec2, radius: f32 },
}

impl Footprint {
    pub fn rect(centre: Vec2, size: Vec2, yaw: f32) -> Self {
        let axis = Vec2::new(libm::cosf(yaw), libm::sinf(yaw));
        Self::Rect {
            centre,
            axis,
            half: size * 0.5,
        }
    }

    /// A world point in the rectangle's own frame.
    #[inline]
    fn to_local(p: Vec2, axis: Vec2) -> Vec2 {
        Vec2::new(p.x * axis.x + p.y * axis.y, p.y * axis.x - p.x * axis.y)
    }

    /// The centre and radius of a circle around the footprint.
    pub fn bounding_circle(&self) -> (Vec2, f32) {
        match *self {
            Self::Rect { centre, half, .. } => (centre, half.length()),
            Self::Circle { centre, radius } => (centre, radius),
        }
    }

    pub fn aabb(&self) -> Aabb {
        match *self {
            Self::Rect { centre, axis, half } => {
                let ex = (axis * half.x).abs() + (axis.perp() * half.y).abs();
                Aabb {
                    min: centre - ex,
                    max: centre + ex,
                }
            }
            Self::Circle { centre, radius } => Aabb {
                min: centre - Vec2::splat(radius),
                max: centre + Vec2::splat(radius),
            },
        }
    }

    /// The parameters `(t_in, t_out)` between which `origin + t · dir` is inside the
    /// footprint, if the line meets it at all. `dir` need not be a unit vector; `t_in` may be
    /// negative when the origin is inside.
    #[inline]
    pub fn ray_interval(&self, origin: Vec2, dir: Vec2) -> Option<(f32, f32)> {
        match *self {
            Self::Rect { centre, axis, half } => {
                let o = Self::to_local(origin - centre, axis);
                let d = Self::to_local(dir, axis);
                slab_interval(o, d, half)
            }
            Self::Circle { centre, radius } => circle_interval(origin - centre, dir, radius),
        }
    }

    /// Distance from `p` to the footprint, 0 inside it.
    pub fn distance(&self, p: Vec2) -> f32 {
        match *self {
            Self::Rect { centre, axis, half } => {
                let local = Self::to_local(p - centre, axis).abs();
                (local - half).max(Vec2::ZERO).length()
            }
            Self::Circle { centre, radius } => ((p - centre).length() - radius).max(0.0),
        }
    }

    /// The point of the footprint nearest to `p` (`p` itself inside it).
    pub fn closest_point(&self, p: Vec2) -> Vec2 {
        match *self {
            Self::Rect { centre, axis, half } => {
                let local = Self::to_local(p - centre, axis).clamp(-half, half);
                centre + axis * local.x + axis.perp() * local.y
            }
            Self::Circle { centre, radius } => {
                let offset = p - centre;
                if offset.length() <= radius {
                    p
                } else {
                    centre + offset.normalize() * radius
                }
            }
        }
    }

    /// The first fraction `t` in [0, 1] of the move `start → start + delta` at which a disc of
    /// `radius` centred on the moving point touches the footprint (continuous collision
    /// detection: the disc's path is tested, not only where it ends). `None` if it never does,
    /// or if the disc already overlaps and the move takes it away.
    pub fn sweep_disc(&self, start: Vec2, delta: Vec2, radius: f32) -> Option<f32> {
        if self.distance(start) < radius {
            // Already touching: refuse moves that go deeper, allow those that back out.
            let away = start + delta * 1e-3;
            return (self.distance(away) <= self.distance(start)).then_some(0.0);
        }
        let hit = match *self {
            Self::Circle { centre, radius: r } => {
                circle_interval(start - centre, delta, r + radius).map(|(t_in, _)| t_in)
            }
            Self::Rect { centre, axis, half } => {
                let o = Self::to_local(start - centre, axis);
                let d = Self::to_local(delta, axis);
                sweep_rounded_rect(o, d, half, radius)
            }
        }?;
        (0.0..=1.0).contains(&hit).then_some(hit)
    }
}

/// Ray against the box |x| ≤ half.x, |y| ≤ half.y (slab method).
#[inline]
fn slab_interval(o: Vec2, d: Vec2, half: Vec2) -> Option<(f32, f32)> {
    let mut t_in = f32::NEG_INFINITY;
    let mut t_out = f32::INFINITY;
    for (o, d, h) in [(o.x, d.x, half.x), (o.y, d.y, half.y)] {
        if d.abs() < 1e-12 {
            if o.abs() > h {
                return None;
            }
        } else {
            let inv = 1.0 / d;
            let (a, b) = ((-h - o) * inv, (h - o) * inv);
            t_in = t_in.max(a.min(b));
            t_out = t_out.min(a.max(b));
        }
    }
    (t_in <= t_out).then_some((t_in, t_out))
}

/// Ray `o + t d` against the circle of `radius` around the origin.
///
/// The discriminant (o·d)² − |d|²(|o|² − r²) is computed as |d|² r² − (o × d)², the same
/// number by Lagrange's identity. The first form subtracts two products of nearly equal size
/// when the ray starts metres from a thin leg and grazes it, and in f32 lost the hit: in `lab`
/// a ray passing 9 to 41 µm inside a 25 mm leg's edge 2.8 m away read the wall behind it. The
/// second form subtracts only numbers of the leg's own scale.
#[inline]
fn circle_interval(o: Vec2, d: Vec2, radius: f32) -> Option<(f32, f32)> {
    let a = d.dot(d);
    if a == 0.0 {
        return None;
    }
    let half_b = o.dot(d);
    let cross = o.perp_dot(d);
    let disc = a * radius * radius - cross * cross;
    if disc < 0.0 {
        return None;
    }
    let root = disc.sqrt();
    Some(((-half_b - root) / a, (-half_b + root) / a))
}

/// First contact of a point moving from `o` by `d` with the rectangle of half-size `half`
/// grown by `radius` with rounded corners (the set of centres where a disc touches the
/// rectangle). `o` is outside that set.
fn sweep_rounded_rect(o: Vec2, d: Vec2, half: Vec2, radius: f32) -> Option<f32> {
    let (t_in, _) = slab_interval(o, d, half + Vec2::splat(radius))?;
    let t = t_in.max(0.0);
    let q = o + d * t;
    if q.x.abs() > half.x && q.y.abs() > half.y {
        // Entered the grown box in a corner square: the true boundary there is the corner's
        // circle, and a ray that misses it misses the rounded rectangle altogether.
        let corner = Vec2::new(half.x.copysign(q.x), half.y.copysign(q.y));
        circle_interval(o - corner, d, radius).map(|(t_in, _)| t_in)
    } else {
        Some(t_in)
    }
}

/// A footprint extruded from `z_min` to `z_max`, remembering which world shape it came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Prism {
    pub footprint: Footprint,
    pub z_min: f32,
    pub z_max: f32,
    /// Index of the shape in `World::shapes` this prism belongs to.
    pub shape: u32,
}

impl Prism {
    /// Whether a horizontal ray at height `z` can hit it.
    #[inline]
    pub fn spans_height(&self, z: f32) -> bool {
        self.z_min <= z && z <= self.z_max
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ray_grazing_a_thin_leg_metres_away_still_hits_it() {
        // A 25 mm leg 2 to 4 m away, the ray's line passing 9 to 41 µm inside its edge (the
        // `lab` case), from many directions: every such ray hits, near the leg's distance.
        let radius = 0.0125;
        let mut rays = 0;
        for step in 0..200 {
            let angle = step as f32 * 0.0314;
            let distance = 2.0 + (step % 9) as f32 * 0.25;
            let inside_um = 9.0 + (step % 33) as f32;
            let d = Vec2::from_angle(angle) * (1.0 + (step % 5) as f32 * 0.1);
            let unit = d.normalize();
            let o = -unit * distance + unit.perp() * (radius - inside_um * 1e-6);
            let (t_in, t_out) = circle_interval(o, d, radius).unwrap_or_else(|| {
                panic!("{inside_um} µm inside at {distance} m, direction {angle}: missed")
            });
            let hit = t_in * d.length();
            assert!(
                (hit - distance).abs() < 0.005 && t_in <= t_out,
                "{hit} m, not {distance}"
            );
            rays += 1;
        }
        assert_eq!(rays, 200);
        // A ray passing 20 µm outside misses.
        let d = Vec2::from_angle(1.1);
        assert!(circle_interval(-d * 2.8 + d.perp() * (radius + 20e-6), d, radius).is_none());
    }

    #[test]
    fn ray_enters_and_leaves_a_rotated_rect() {
        let rect = Footprint::rect(
            Vec2::new(3.0, 0.0),
            Vec2::new(1.0, 2.0),
            core::f32::consts::FRAC_PI_2,
        );
        // Rotated by 90°: 2 m along x, 1 m along y.
        let (t_in, t_out) = rect.ray_interval(Vec2::ZERO, Vec2::X).unwrap();
        assert!(
            (t_in - 2.0).abs() < 1e-5 && (t_out - 4.0).abs() < 1e-5,
            "{t_in} {t_out}"
        );
        assert!(
            rect.ray_interval(Vec2::new(0.0, 0.6), Vec2::X).is_none(),
            "passes beside it"
        );
    }

    #[test]
    fn closest_point_is_on_the_outline_and_as_far_as_distance_says() {
        let rect = Footprint::rect(Vec2::new(1.0, 2.0), Vec2::new(2.0, 1.0), 0.7);
        let disc = Footprint::Circle {
            centre: Vec2::new(-1.0, 0.5),
            radius: 0.4,
        };
        for footprint in [rect, disc] {
            for p in [
                Vec2::new(4.0, 2.0),
                Vec2::new(1.0, -1.0),
                Vec2::new(-3.0, 3.0),
                Vec2::new(0.0, 0.0),
            ] {
                let q = footprint.closest_point(p);
                assert!(
                    ((q - p).length() - footprint.distance(p)).abs() < 1e-5,
                    "{footprint:?} {p}"
                );
                assert!(footprint.distance(q) < 1e-5, "on the footprint");
            }
        }
        assert_eq!(rect.closest_point(Vec2::new(1.0, 2.0)), Vec2::new(1.0, 2.0));
    }

    #[test]
    fn disc_sweep_stops_at_first_contact() {
        let wall = Footprint::rect(Vec2::new(2.0, 0.0), Vec2::new(0.2, 4.0), 0.0);
        // Face at x = 1.9; a disc of 0.2 touches when its centre reaches 1.7.
        let t = wall
            .sweep_disc(Vec2::ZERO, Vec2::new(3.4, 0.0), 0.2)
            .unwrap();
        assert!((t - 0.5).abs() < 1e-5, "{t}");
        let pillar = Footprint::Circle {
            centre: Vec2::new(1.0, 0.0),
            radius: 0.3,
        };
        let t = pillar
            .sweep_disc(Vec2::ZERO, Vec2::new(1.0, 0.0), 0.2)
            .unwrap();
        assert!((t - 0.5).abs() < 1e-5, "{t}");
    }

    #[test]
    fn disc_sweep_rounds_the_corners() {
        let block = Footprint::rect(Vec2::ZERO, Vec2::new(2.0, 2.0), 0.0);
        let above = block.sweep_disc(Vec2::new(-3.0, 1.3), Vec2::new(6.0, 0.0), 0.2);
        assert!(
            above.is_none(),
            "0.3 above the top face clears a disc of 0.2"
        );
        let beside = block.sweep_disc(Vec2::new(1.21, 3.0), Vec2::new(0.0, -6.0), 0.2);
        assert!(beside.is_none(), "0.21 beside the side face clears it");
        let t = block
            .sweep_disc(Vec2::new(1.19, 3.0), Vec2::new(0.0, -6.0), 0.2)
            .unwrap();
        let stop = Vec2::new(1.19, 3.0) + Vec2::new(0.0, -6.0) * t;
        assert!(
            stop.y > 1.0,
            "caught by the rounded corner, above the side face: {stop}"
        );
        assert!(
            ((stop - Vec2::ONE).length() - 0.2).abs() < 1e-4,
            "stops 0.2 from the corner"
        );
        let t = block
            .sweep_disc(Vec2::new(3.0, 3.0), Vec2::new(-2.0, -2.0), 0.2)
            .unwrap();
        let stop = Vec2::new(3.0, 3.0) + Vec2::new(-2.0, -2.0) * t;
        assert!(
            ((stop - Vec2::ONE).length() - 0.2).abs() < 1e-4,
            "diagonal approach"
        );
    }

    #[test]
    fn overlapping_disc_may_back_out_but_not_go_deeper() {
        let pillar = Footprint::Circle {
            centre: Vec2::ZERO,
            radius: 0.5,
        };
        let start = Vec2::new(0.6, 0.0);
        assert_eq!(
            pillar.sweep_disc(start, Vec2::new(-0.1, 0.0), 0.2),
            Some(0.0)
        );
        assert_eq!(pillar.sweep_disc(start, Vec2::new(0.1, 0.0), 0.2), None);
    }
}
