//! Where a run's bodies were along the way, so that a row's error is the
//! largest along the run and not the error at its end alone.
//!
//! The end alone can hide a wrong run: a crawl that comes back to where it
//! started, a rotation that ends aligned with the field whatever it did on
//! the way, a channel at the width it kept. Every run of the bench (the
//! world under recorded currents, the error-controlled world, the
//! simulator) notes its bodies every [`EVERY_S`] of simulated time.

use crate::robot::world::World;

/// Simulated time between two marks (s). Every step and tick the bench uses
/// divides it, so each mark falls on the end of a step.
pub const EVERY_S: f64 = 0.05;

/// How far past a mark's time a step may end and still be the step that
/// reaches it (s): steps' ends drift from their multiples by rounding only.
const SLACK_S: f64 = 1e-9;

/// The bodies at one mark.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Module {
    x_m: f64,
    y_m: f64,
    psi_rad: f64,
}

/// The bodies of a run at every [`EVERY_S`], from the first mark after the
/// start.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Track {
    /// The next mark's time (s).
    next_s: f64,
    /// Per mark, every module in the world's order.
    modules: Vec<Module>,
    /// Modules per mark.
    per_mark: usize,
    /// Per mark: the cylinder's rear face (m), if there is one.
    cylinder: Vec<Option<[f64; 2]>>,
    /// Per mark: the channel's width (m), if there is a wall.
    wall: Vec<Option<f64>>,
}

/// The largest differences between two tracks of the same scene, over the
/// marks both reached.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Deviation {
    /// Largest distance between a module's (or the cylinder's) position, or
    /// between the channel's widths (mm).
    pub pos_mm: f64,
    /// Largest difference of a module's heading (degrees).
    pub heading_deg: f64,
}

impl Track {
    /// An empty track whose first mark is [`EVERY_S`] after time zero.
    pub fn new() -> Track {
        Track {
            next_s: EVERY_S,
            ..Track::default()
        }
    }

    /// The time of the next mark (s): where a run that steps in chunks
    /// should end its chunk.
    pub fn next_s(&self) -> f64 {
        self.next_s
    }

    /// Notes `world` if its time has reached the next mark. Cheap when it
    /// has not (one comparison), so a run calls it after every step.
    #[inline]
    pub fn note(&mut self, world: &World) {
        if world.time + SLACK_S < self.next_s {
            return;
        }
        self.per_mark = world.modules.len();
        self.modules.extend(world.modules.iter().map(|m| Module {
            x_m: m.pose.x,
            y_m: m.pose.y,
            psi_rad: m.pose.psi,
        }));
        self.cylinder.push(world.cylinder_position());
        self.wall.push(world.wall_width());
        self.next_s += EVERY_S;
    }

    /// Marks noted.
    pub fn len(&self) -> usize {
        self.wall.len()
    }

    /// Whether no mark was noted.
    pub fn is_empty(&self) -> bool {
        self.wall.is_empty()
    }

    /// The largest differences from `other` over the marks both noted.
    pub fn deviation(&self, other: &Track) -> Deviation {
        let mut d = Deviation::default();
        let marks = self.len().min(other.len());
        if self.per_mark != other.per_mark {
            return d;
        }
        let n = self.per_mark;
        for (a, b) in self.modules[..marks * n]
            .iter()
            .zip(&other.modules[..marks * n])
        {
            d.pos_mm = d.pos_mm.max((a.x_m - b.x_m).hypot(a.y_m - b.y_m) * 1e3);
            d.heading_deg = d
                .heading_deg
                .max((a.psi_rad - b.psi_rad).to_degrees().abs());
        }
        for (a, b) in self.cylinder.iter().zip(&other.cylinder).take(marks) {
            if let (Some(a), Some(b)) = (a, b) {
                d.pos_mm = d.pos_mm.max((a[0] - b[0]).hypot(a[1] - b[1]) * 1e3);
            }
        }
        for (a, b) in self.wall.iter().zip(&other.wall).take(marks) {
            if let (Some(a), Some(b)) = (a, b) {
                d.pos_mm = d.pos_mm.max((a - b).abs() * 1e3);
            }
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mark_is_noted_once_its_time_is_reached_and_compared_along_the_way() {
        let scene = crate::scenes::load("crawl").unwrap();
        let mut world = World::from_scene(&scene).unwrap();
        let mut a = Track::new();
        world.time = 0.049;
        a.note(&world);
        assert!(a.is_empty());
        world.time = 0.05 - 1e-12;
        a.note(&world);
        assert_eq!((a.len(), a.next_s()), (1, 0.1));
        // A second run that was 2 mm off at the first mark and back at the
        // second: the end agrees, the track does not.
        let mut b = Track::new();
        world.modules[0].pose.y += 0.002;
        world.modules[0].pose.psi += 0.01;
        b.note(&world);
        world.modules[0].pose.y -= 0.002;
        world.modules[0].pose.psi -= 0.01;
        world.time = 0.1;
        a.note(&world);
        b.note(&world);
        let d = a.deviation(&b);
        assert!((d.pos_mm - 2.0).abs() < 1e-9, "{d:?}");
        assert!((d.heading_deg - 0.01f64.to_degrees()).abs() < 1e-9);
        assert_eq!(a.deviation(&a), Deviation::default());
    }
}
