//! The robot in a scene: planar pose, locomotion and the objects it acts on.
//!
//! A [`World`] is built from a [`Scene`] and holds only the models the scene
//! lists: one or two kirigami modules (each a [`Unit`] with its tilt-angle
//! dynamics, a planar [`Pose`] and rigid-body rotation), ground friction
//! ([`feet`]: crawling in State \[0\]), a water region ([`swim`]), a compliant
//! channel wall ([`wall`]) and a pushed cylinder ([`push`]).
//!
//! The caller owns the field: [`World::step`] takes a function from a global
//! position (m) to the global field (T) there, so the same world runs under
//! the uniform centre field or under the exact map of the coils.
//! [`World::field_at`] lists the points where the field is needed. The world
//! turns the global field into each module's body frame with its heading.
//!
//! Per step and module: the field at the module's centre is held over the
//! step ([`World::step_in_time`] takes it at the step's midpoint in time);
//! the tilt angle is advanced (the unit's dynamics plus the wall's force,
//! with snaps located as events); then the body translates (feet on the
//! ground, paddles in water, or the coupled push model) and turns under the
//! in-plane torque `m_net × B`. docs/robot-model.md states every modelling
//! choice.

pub mod adaptive;
pub mod feet;
pub mod pose;
pub mod push;
pub mod sample;
pub mod swim;
pub mod tilt;
pub mod wall;

use crate::integrate::Integrator;
use crate::robot::unit::{Magnetisation, Phase, PhaseTracker, Snap, Unit, UnitParams, UnitState};
use crate::scene::{Fidelity, Model, Preset, RobotSpec, Scene, SceneError, StableState};

pub use pose::{HeadingCache, Pose};
pub use sample::{ModuleSample, Sample};

use feet::{Friction, Support};
use push::{Cylinder, PushOde};
use swim::Water;
use tilt::TiltOde;
use wall::Wall;

/// Largest step [`World::step`] accepts (s); longer steps are refused rather
/// than silently split into an unbounded number of sub-steps.
pub const MAX_STEP_S: f64 = 1.0;

/// Stiffness of the elastic contact between the front row and the cylinder
/// (N/m): stiff against the forces involved (tens of mN give a few µm of
/// overlap), soft enough for the implicit integrator at the scene's step.
pub const CYLINDER_CONTACT_STIFFNESS: f64 = 2000.0;

/// Why a step failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StepError {
    /// The step is not a positive finite number.
    #[error("step {0} s is not a positive finite number")]
    InvalidStep(f64),
    /// The step is longer than [`MAX_STEP_S`].
    #[error("step {dt} s is longer than the largest accepted step {max} s")]
    StepTooLarge {
        /// The step asked for (s).
        dt: f64,
        /// The largest accepted (s).
        max: f64,
    },
    /// The field function returned a non-finite value.
    #[error("field at {at:?} m is not finite: {b:?} T")]
    NonFiniteField {
        /// Where (m).
        at: [f64; 3],
        /// What it returned (T).
        b: [f64; 3],
    },
    /// The integrator refused or failed the step.
    #[error("module {module}: {source}")]
    Integrator {
        /// Index of the module.
        module: usize,
        /// The integrator's error.
        source: crate::integrate::Error,
    },
    /// The state became non-finite.
    #[error("module {0}: state is not finite")]
    NonFinite(usize),
    /// The world holds a model the chosen stepping does not cover.
    #[error("{0}")]
    Unsupported(&'static str),
    /// The error control shrank the step below its floor.
    #[error("module {module}: the adaptive step fell below its floor at t = {t} s")]
    StepUnderflow {
        /// Index of the module.
        module: usize,
        /// Where (s).
        t: f64,
    },
}

/// One kirigami module in the world.
#[derive(Debug, Clone)]
pub struct Module {
    /// Label (from the scene, or the preset name).
    pub label: String,
    /// The unit: parameters and magnetisation.
    pub unit: Unit,
    /// Tilt angle and rate.
    pub tilt: UnitState,
    /// Phase classification with hysteresis.
    pub tracker: PhaseTracker,
    /// Planar pose.
    pub pose: Pose,
    /// Global in-plane velocity (m/s), used in water (the body has inertia
    /// there); zero on the ground.
    pub velocity: [f64; 2],
    /// Mass (kg).
    pub mass: f64,
    /// Held in place: the pose never changes.
    pub pinned: bool,
    /// Every snap and when it happened (s).
    pub snaps: Vec<(f64, Snap)>,
    /// Global field at the module during the last step (T).
    pub field: [f64; 3],
    /// Whether the module was in the water during the last step.
    pub in_water: bool,
    /// Yaw rate (rad/s) of a module swimming: in the water the yaw has
    /// inertia and hydrodynamic damping ([`swim`]); on the ground it is
    /// overdamped and this stays zero.
    pub yaw_rate: f64,
    /// Immersion `[front, rear]` of the paddles during the last step (0
    /// unless swimming): the water they carried along ([`swim::Water::advance`]).
    pub paddles_in: [f64; 2],
    /// The rotation at the pose's heading, kept between steps.
    pub heading: HeadingCache,
}

impl Module {
    /// Builds a module from its scene entry.
    pub fn from_spec(spec: &RobotSpec) -> Result<Module, String> {
        let params = unit_params(spec)?;
        let magnetisation = match (spec.disk_angles_deg, spec.preset) {
            (Some(deg), _) => Magnetisation::from_deg(deg),
            (None, Preset::Ys) => Magnetisation::ys(),
            (None, Preset::Xs) => Magnetisation::xs(),
        };
        let unit = Unit {
            params,
            magnetisation,
        };
        let theta = match spec.state {
            StableState::Closed => 0.0,
            StableState::Open => unit
                .open_angle()
                .ok_or("State [1] requested but the unit has no interior second minimum")?,
        };
        let label = spec.label.clone().unwrap_or_else(|| match spec.preset {
            Preset::Ys => "ys".into(),
            Preset::Xs => "xs".into(),
        });
        Ok(Module {
            label,
            tracker: PhaseTracker::new(&unit, theta),
            unit,
            tilt: UnitState::at_rest(theta),
            pose: Pose {
                x: spec.position_mm[0] * 1e-3,
                y: spec.position_mm[1] * 1e-3,
                psi: spec.heading_deg.to_radians(),
            },
            velocity: [0.0; 2],
            mass: spec.mass_g * 1e-3,
            pinned: spec.pinned,
            snaps: Vec::new(),
            field: [0.0; 3],
            in_water: false,
            yaw_rate: 0.0,
            paddles_in: [0.0; 2],
            heading: HeadingCache::default(),
        })
    }

    /// Weight (N).
    pub fn weight(&self) -> f64 {
        self.mass * push::G
    }

    /// In-plane moment of inertia about the centre (kg m²), the mass in
    /// the four facets (uniform squares of side `Lx`) at their centres
    /// `(±Lx/2, ±s/2)`, `s` the row spacing: `m (Lx²/6 + Lx²/4 + s²/4)`.
    /// Closed (`s = Lx`) that is a square sheet of side `2 Lx`,
    /// `m (2 Lx)² / 6`; open to State \[1\] about four times as much.
    pub fn yaw_inertia(&self) -> f64 {
        let (lx, s) = (self.unit.params.lx_m, self.row_spacing());
        self.mass * (lx * lx / 6.0 + 0.25 * lx * lx + 0.25 * s * s)
    }

    /// Spacing of the two rows of facets along body Y (m) at tilt angle
    /// `theta_a` ([`Unit::row_spacing`]).
    pub fn row_spacing_at(&self, theta_a: f64) -> f64 {
        self.unit.row_spacing(theta_a)
    }

    /// Spacing of the two rows at the module's tilt angle now (m).
    pub fn row_spacing(&self) -> f64 {
        self.row_spacing_at(self.tilt.theta_a)
    }

    /// The lever (m) of the rows' Coulomb torque against turning on the
    /// ground with the rows `spacing` (m) apart, `μ W` times it: each row
    /// stands on its two facets, whose centres lie half a facet along body
    /// X and half the row spacing along body Y from the centre, all at the
    /// same distance. A turning body slides every contact along its own
    /// circle, so the friction of each acts at that distance, however the
    /// weight is shared between the rows (a row's centroid, half the
    /// spacing, would give less).
    pub fn turning_lever_of_spacing(&self, spacing: f64) -> f64 {
        0.5 * self.unit.params.lx_m.hypot(spacing)
    }

    /// The turning lever at the module's tilt angle now (m).
    pub fn turning_lever(&self) -> f64 {
        self.turning_lever_of_spacing(self.row_spacing())
    }

    /// The sheet as the water sees it now ([`swim::Sheet`]).
    pub fn sheet(&self) -> swim::Sheet {
        swim::Sheet {
            facet: self.unit.params.lx_m,
            row_spacing: self.row_spacing(),
        }
    }

    /// The phase (State \[0\] or \[1\]).
    pub fn phase(&self) -> Phase {
        self.tracker.phase
    }

    /// Body-frame torque `m_net × B` (N m) for a body-frame field `b` (T).
    pub fn torque(&self, b: [f64; 3]) -> [f64; 3] {
        torque_of(self.unit.net_moment(self.tilt.theta_a), b)
    }
}

/// Body-frame torque `m_net × B` (N m) of a net moment `mn` (A m²) in a
/// body-frame field `b` (T).
fn torque_of(mn: [f64; 2], b: [f64; 3]) -> [f64; 3] {
    [mn[1] * b[2], -mn[0] * b[2], mn[0] * b[1] - mn[1] * b[0]]
}

/// The unit parameters of a module: the unit model's defaults with the
/// scene's overrides (study units converted to SI). Damping keeps its ratio
/// and the stops their factor when the stiffness changes.
fn unit_params(spec: &RobotSpec) -> Result<UnitParams, String> {
    let o = &spec.unit;
    let mut p = UnitParams::with_modulus(o.e_mpa.map_or(UnitParams::default().e_pa, |e| e * 1e6));
    let set = |v: Option<f64>, scale: f64, field: &mut f64| {
        if let Some(v) = v {
            *field = v * scale;
        }
    };
    set(o.le_mm, 1e-3, &mut p.le_m);
    set(o.lx_mm, 1e-3, &mut p.lx_m);
    set(o.lc_mm, 1e-3, &mut p.lc_m);
    set(o.lt_mm, 1e-3, &mut p.lt_m);
    set(o.h_mm, 1e-3, &mut p.h_m);
    set(o.beam_width_mm, 1e-3, &mut p.beam_width_m);
    set(o.nu, 1.0, &mut p.nu);
    set(o.m_a_per_m, 1.0, &mut p.m_a_per_m);
    set(o.v_cm3, 1e-6, &mut p.v_m3);
    let all = [
        p.le_m,
        p.lx_m,
        p.lc_m,
        p.lt_m,
        p.h_m,
        p.beam_width_m,
        p.e_pa,
        p.m_a_per_m,
        p.v_m3,
    ];
    if all.iter().any(|v| !(v.is_finite() && *v > 0.0)) || !(0.0..0.5).contains(&p.nu) {
        return Err("unit parameters must be positive and 0 <= nu < 0.5".into());
    }
    // Inertia, stops and damping as the unit model derives them, for this
    // module's own mass.
    p.mass_kg = spec.mass_g * 1e-3;
    Ok(p.with_derived_dynamics())
}

/// The simulated scene: modules and the objects around them.
#[derive(Debug, Clone)]
pub struct World {
    /// Scene name.
    pub name: String,
    /// Simulated time (s).
    pub time: f64,
    /// Internal step (s): [`World::step`] splits longer steps into these.
    pub dt: f64,
    /// Tilt-angle integrator.
    pub integrator: Integrator,
    /// How the tilt angle is advanced.
    pub fidelity: Fidelity,
    /// The modules (none in a coil-only scene).
    pub modules: Vec<Module>,
    /// Ground friction, if modelled (else a module on land does not translate).
    pub friction: Option<Friction>,
    /// Whether a module on the ground has in-plane inertia (the scene's
    /// `friction.inertia`): its centre's velocity is then a state.
    pub body_inertia: bool,
    /// Rotational drag of every module (N m s/rad).
    pub rotation_drag: f64,
    /// The water region, if modelled.
    pub water: Option<Water>,
    /// The channel wall, if modelled.
    pub wall: Option<Wall>,
    /// The cylinder and its state `[y_rear, v_rear, y_cyl, v_cyl, Ω_cyl]`
    /// along module 0's initial body Y, if modelled.
    pub cylinder: Option<(Cylinder, [f64; 5])>,
    /// Global field at the centre of the workspace during the last step (T),
    /// recorded for scenes without a robot.
    pub field_centre: [f64; 3],
    /// Error control when the scene asks for adaptive stepping
    /// ([`adaptive`]); `None` steps at [`World::dt`].
    pub adaptive: Option<adaptive::Tolerance>,
    /// The module-0 frame the cylinder is measured in: its initial pose.
    push_frame: Pose,
}

impl World {
    /// Builds the models `scene` lists, and nothing else.
    pub fn from_scene(scene: &Scene) -> Result<World, SceneError> {
        scene.validate()?;
        let invalid = |reason: String| SceneError::Invalid {
            scene: scene.name.clone(),
            reason,
        };
        let modules = if scene.has(Model::Robot) {
            scene
                .robot
                .iter()
                .enumerate()
                .map(|(i, r)| Module::from_spec(r).map_err(|e| invalid(format!("robot {i}: {e}"))))
                .collect::<Result<Vec<_>, _>>()?
        } else {
            Vec::new()
        };
        let friction =
            (scene.has(Model::Friction) || scene.has(Model::Cylinder)).then_some(Friction {
                mu: scene.friction.mu,
                v_slip: scene.friction.slip_velocity_mm_s * 1e-3,
            });
        let water = scene.has(Model::Water).then(|| {
            let w = &scene.water;
            Water {
                x_range: w.x_mm.map(|v| v * 1e-3),
                y_range: w.y_mm.map(|v| v * 1e-3),
                density: w.density_kg_m3,
                body_cd: w.body_drag_coefficient,
                sheet_thickness: w.sheet_thickness_mm * 1e-3,
                paddle_cd: w.paddle_drag_coefficient,
                paddle_area: w.paddle_area_mm2 * 1e-6,
                paddle_added_mass_coefficient: w.paddle_added_mass_coefficient,
            }
        });
        let wall = scene.has(Model::Wall).then(|| {
            let w = &scene.wall;
            Wall {
                rest_width: w.rest_width_mm * 1e-3,
                robot_width: w.robot_width_mm * 1e-3,
                stiffness: w.stiffness_n_per_m,
                yield_force: w.yield_force_mn * 1e-3,
                set: 0.0,
                mu: w.mu,
                y_range: w.y_mm.map(|v| v * 1e-3),
            }
        });
        let push_frame = modules.first().map_or(Pose::default(), |m| m.pose);
        let cylinder = if scene.has(Model::Cylinder) {
            if scene.fidelity != Fidelity::Dynamic {
                return Err(invalid("model `cylinder` needs fidelity `dynamic`".into()));
            }
            let c = &scene.cylinder;
            let m0 = &modules[0];
            // The rear row at −Lx/2 from the centre, the front row one
            // row spacing ahead of it.
            let half = 0.5 * m0.unit.params.lx_m;
            let front = m0.row_spacing() - half;
            Some((
                Cylinder {
                    mass: c.mass_g * 1e-3,
                    mu: c.mu,
                    radius: 0.5 * c.diameter_mm * 1e-3,
                    inertia_factor: c.inertia_factor,
                    rolling_resistance: c.rolling_resistance,
                    contact_stiffness: CYLINDER_CONTACT_STIFFNESS,
                    gap: c.gap_mm * 1e-3,
                    backstop: c.backstop.then_some(-half),
                },
                [-half, 0.0, front + c.gap_mm * 1e-3, 0.0, 0.0],
            ))
        } else {
            None
        };
        Ok(World {
            name: scene.name.clone(),
            time: 0.0,
            dt: scene.dt_s,
            integrator: scene.integrator,
            fidelity: scene.fidelity,
            modules,
            friction,
            body_inertia: scene.friction.inertia,
            rotation_drag: scene.rotation.drag_nms,
            water,
            wall,
            cylinder,
            field_centre: [0.0; 3],
            adaptive: scene.adaptive.map(|a| adaptive::Tolerance {
                pair: a.method,
                tol: a.tol,
                max_step_s: a.max_step_s,
            }),
            push_frame,
        })
    }

    /// The global points (m) where the field is needed: each module's
    /// centre, or the workspace centre when there is no module.
    pub fn field_at(&self) -> Vec<[f64; 3]> {
        if self.modules.is_empty() {
            vec![[0.0; 3]]
        } else {
            self.modules
                .iter()
                .map(|m| m.pose.point([0.0, 0.0]))
                .collect()
        }
    }

    /// Advances by `dt` (s) under the global field `field(position)` (T at a
    /// global position in m). Steps longer than the scene's `dt_s` are split
    /// into equal sub-steps no longer than it; the field is evaluated at the
    /// start of each sub-step.
    pub fn step(&mut self, dt: f64, field: &dyn Fn([f64; 3]) -> [f64; 3]) -> Result<(), StepError> {
        self.step_in_time(dt, &|p, _| field(p))
    }

    /// [`World::step`] under a field that changes in time,
    /// `field(position, t)`: each sub-step takes it at the sub-step's
    /// midpoint in time (the position at its start).
    pub fn step_in_time(
        &mut self,
        dt: f64,
        field: &dyn Fn([f64; 3], f64) -> [f64; 3],
    ) -> Result<(), StepError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(StepError::InvalidStep(dt));
        }
        if dt > MAX_STEP_S {
            return Err(StepError::StepTooLarge {
                dt,
                max: MAX_STEP_S,
            });
        }
        let n = (dt / self.dt).ceil().max(1.0) as usize;
        let h = dt / n as f64;
        for _ in 0..n {
            let mid = self.time + 0.5 * h;
            self.substep(h, &|p| field(p, mid))?;
        }
        Ok(())
    }

    /// One sub-step of `h` (s).
    fn substep(&mut self, h: f64, field: &dyn Fn([f64; 3]) -> [f64; 3]) -> Result<(), StepError> {
        // The centre's field is only reported when there is no module (the
        // exact map costs as much as a module's own field).
        if self.modules.is_empty() {
            let at = [0.0; 3];
            let b = field(at);
            if !b.iter().all(|v| v.is_finite()) {
                return Err(StepError::NonFiniteField { at, b });
            }
            self.field_centre = b;
        }
        for i in 0..self.modules.len() {
            // The centre, without the rotation `Pose::point` would take.
            let at = {
                let p = &self.modules[i].pose;
                [p.x, p.y, 0.0]
            };
            let b = field(at);
            if !b.iter().all(|v| v.is_finite()) {
                return Err(StepError::NonFiniteField { at, b });
            }
            self.modules[i].field = b;
            self.advance_module(i, h, b)?;
            let m = &self.modules[i];
            let finite = [m.tilt.theta_a, m.tilt.omega, m.pose.x, m.pose.y, m.pose.psi]
                .iter()
                .all(|v| v.is_finite());
            if !finite {
                return Err(StepError::NonFinite(i));
            }
        }
        self.time += h;
        Ok(())
    }

    /// Advances module `i` by `h` under the global field `b_global`.
    fn advance_module(&mut self, i: usize, h: f64, b_global: [f64; 3]) -> Result<(), StepError> {
        let t = self.time;
        let integ = |source| StepError::Integrator { module: i, source };
        let rot = {
            let m = &mut self.modules[i];
            m.heading.at(m.pose.psi)
        };
        let b = rot.to_body(b_global);
        let in_water = {
            let m = &self.modules[i];
            self.water.is_some_and(|w| w.contains(m.pose.x, m.pose.y))
        };
        let in_channel = {
            let m = &self.modules[i];
            self.wall.filter(|w| w.contains(m.pose.y))
        };
        self.modules[i].in_water = in_water;
        let theta_old = self.modules[i].tilt.theta_a;

        // Tilt angle, and with a cylinder the coupled push along body Y.
        let mut push_shift = None;
        if let (0, Some((cyl, state))) = (i, self.cylinder.as_mut()) {
            let m = &mut self.modules[0];
            let friction = self.friction.unwrap_or(Friction {
                mu: 0.0,
                v_slip: 1e-3,
            });
            let load = feet::support(m.weight(), m.torque(b)[0], m.row_spacing());
            let ode = PushOde {
                unit: &m.unit,
                b_body: [b[0], b[1]],
                robot_mass: m.mass,
                load,
                friction,
                cylinder: cyl,
            };
            let x0 = [
                m.tilt.theta_a,
                m.tilt.omega,
                state[0],
                state[1],
                state[2],
                state[3],
                state[4],
            ];
            let unit = m.unit;
            // The centre, half a row spacing ahead of the rear row.
            let centre = |x: &[f64; 7]| x[2] + 0.5 * unit.row_spacing(x[0]);
            let c0 = centre(&x0);
            // As for a lone unit: a snap ends a sub-step early, located as
            // an event, and the rest of the step follows.
            let (end, mut now, mut x1) = (t + h, t, x0);
            while end - now > 1e-12 * h {
                let level = m.tracker.level();
                let g = move |_t: f64, x: &[f64; 7]| x[0] - level;
                let a =
                    crate::integrate::advance(&self.integrator, &ode, now, &x1, end - now, &[&g])
                        .map_err(integ)?;
                now = a.t;
                x1 = a.x;
                if let Some(snap) = m.tracker.update(x1[0]) {
                    m.snaps.push((now, snap));
                }
            }
            m.tilt = UnitState {
                theta_a: x1[0],
                omega: x1[1],
            };
            *state = [x1[2], x1[3], x1[4], x1[5], x1[6]];
            push_shift = Some(centre(&x1) - c0);
        } else {
            let m = &mut self.modules[i];
            let ode = TiltOde {
                unit: &m.unit,
                b_body: [b[0], b[1]],
                wall: in_channel.as_ref(),
                stiffness: crate::robot::unit::energy::Stiffness::of(&m.unit.params),
            };
            match self.fidelity {
                Fidelity::Dynamic => tilt::integrate(
                    &ode,
                    &self.integrator,
                    &mut m.tracker,
                    &mut m.tilt,
                    t,
                    h,
                    &mut m.snaps,
                )
                .map_err(integ)?,
                Fidelity::QuasiStatic => {
                    tilt::relax(&ode, &mut m.tracker, &mut m.tilt, t + h, &mut m.snaps)
                }
            }
            // The wall keeps what the step pressed beyond its yield.
            if let (Some(w), true) = (self.wall.as_mut(), in_channel.is_some()) {
                let lx = m.unit.params.lx_m;
                w.yield_to(wall::widest_bulge(lx, theta_old, m.tilt.theta_a));
            }
        }

        let m = &mut self.modules[i];
        if m.pinned {
            return Ok(());
        }

        // Translation. The net moment is that of the new tilt throughout:
        // taken once.
        let mn = m.unit.net_moment(m.tilt.theta_a);
        let tau = torque_of(mn, b);
        let mut yaw_hold = 0.0;
        // The paddles carry water only while the module swims.
        let paddles_before = std::mem::take(&mut m.paddles_in);
        if let Some(d) = push_shift {
            m.pose.translate_body_by(rot, [0.0, d]);
            m.velocity = [0.0; 2];
        } else if in_water && m.phase() == Phase::Open {
            // Swimming needs the open unit's moment; the closed unit rests
            // on the bottom and crawls as on land.
            let w = self.water.expect("in_water implies a water model");
            let sheet = m.sheet();
            let load = feet::support(m.weight(), tau[0], sheet.row_spacing);
            let immersion = swim::immersion(m.weight(), load);
            let v_body = rot.to_body([m.velocity[0], m.velocity[1], 0.0]);
            // Floating, the body turns with its own inertia and the water
            // its paddles carry, against the water's drag (paddles and the
            // sheet's edges), not the ground's Coulomb hold and viscous drag.
            let body = swim::Floating {
                mass: m.mass,
                inertia: m.yaw_inertia(),
                velocity: [v_body[0], v_body[1]],
                yaw_rate: m.yaw_rate,
            };
            m.paddles_in = immersion;
            let next = w.advance(&sheet, body, tau[2], immersion, paddles_before, h);
            m.yaw_rate = next.yaw_rate;
            m.pose.psi += h * next.yaw_rate;
            // The new body-frame velocity in the new heading.
            let g = m
                .heading
                .at(m.pose.psi)
                .to_global([next.velocity[0], next.velocity[1], 0.0]);
            m.velocity = [g[0], g[1]];
            m.pose.x += h * g[0];
            m.pose.y += h * g[1];
            return Ok(());
        } else if let Some(fr) = self.friction {
            m.yaw_rate = 0.0;
            let load: Support = feet::support(m.weight(), tau[0], m.row_spacing());
            let ext_rate = (m.unit.extension(m.tilt.theta_a) - m.unit.extension(theta_old)) / h;
            // Both walls press on the beams and hold them by friction: one
            // more force on the rows' balance, kept in place (no allocation
            // per step).
            let extra = in_channel.map(|w| {
                let f = w.force(m.unit.beam_deflection(m.tilt.theta_a));
                yaw_hold += 2.0 * w.mu * f * 0.5 * w.robot_width;
                2.0 * w.mu * f
            });
            // With inertia, the centre's velocity u along body Y follows
            // m (u - u0) / h = ΣF(u) (backward Euler: the friction law is
            // stiff, its stick branch relaxes in m v_slip / (μ N), far
            // below a step); the balance takes the inertia as one more
            // linear term. The body-X velocity, which nothing drives on
            // the ground, is dropped.
            let (linear, momentum) = if self.body_inertia {
                let u0 = rot.to_body([m.velocity[0], m.velocity[1], 0.0])[1];
                (m.mass / h, m.mass / h * u0)
            } else {
                (0.0, 0.0)
            };
            let (vf, vr) = feet::row_velocities_with(&fr, load, ext_rate, momentum, extra, linear);
            let u = 0.5 * (vf + vr);
            m.velocity = if self.body_inertia {
                let g = rot.to_global([0.0, u, 0.0]);
                [g[0], g[1]]
            } else {
                [0.0; 2]
            };

            m.pose.translate_body_by(rot, [0.0, u * h]);
            // Turning on the ground needs the Coulomb torque of the rows'
            // facets.
            yaw_hold += fr.mu * m.weight() * m.turning_lever();
        }

        // Rotation: overdamped, midpoint rule.
        let drag = self.rotation_drag;
        let psi0 = m.pose.psi;
        let r1 = yaw_rate(mn, b, drag, 0.0, yaw_hold);
        m.pose.psi = psi0 + 0.5 * h * r1;
        let b_mid = m.heading.at(m.pose.psi).to_body(b_global);
        let r2 = yaw_rate(mn, b_mid, drag, 0.0, yaw_hold);
        m.pose.psi = psi0 + h * r2;
        Ok(())
    }

    /// The state of the world now.
    pub fn sample(&self) -> Sample {
        let modules = self
            .modules
            .iter()
            .map(|m| ModuleSample {
                label: m.label.clone(),
                x_m: m.pose.x,
                y_m: m.pose.y,
                psi_rad: m.pose.psi,
                theta_a_rad: m.tilt.theta_a,
                state: m.phase().digit(),
                extension_m: m.unit.extension(m.tilt.theta_a),
                in_water: m.in_water,
                b_body_t: m.pose.to_body(m.field),
                b_t: m.field,
            })
            .collect();
        Sample {
            t_s: self.time,
            b_t: self.modules.first().map_or(self.field_centre, |m| m.field),
            modules,
            wall_width_m: self.wall_width(),
            cylinder_m: self.cylinder_position(),
        }
    }

    /// Width of the channel (m), pressed open by any module in it, if there
    /// is a wall.
    pub fn wall_width(&self) -> Option<f64> {
        self.wall.map(|w| {
            self.modules
                .iter()
                .filter(|m| w.contains(m.pose.y))
                .map(|m| w.width(m.unit.beam_deflection(m.tilt.theta_a)))
                .fold(w.free_width(), f64::max)
        })
    }

    /// Global position of the cylinder's rear face (m), if there is one.
    pub fn cylinder_position(&self) -> Option<[f64; 2]> {
        self.cylinder.map(|(_, s)| {
            let p = self.push_frame.point([0.0, s[2]]);
            [p[0], p[1]]
        })
    }
}

/// The turn rate (rad/s) of an overdamped module of net moment `mn`: the
/// in-plane magnetic torque plus `extra`, less a Coulomb holding torque
/// `hold`, over the drag.
fn yaw_rate(mn: [f64; 2], b_body: [f64; 3], drag: f64, extra: f64, hold: f64) -> f64 {
    let tau = torque_of(mn, b_body)[2] + extra;
    let net = (tau.abs() - hold).max(0.0);
    tau.signum() * net / drag
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_open_units_rows_are_its_extension_further_apart() {
        let spec: RobotSpec = toml::from_str("preset = \"ys\"").unwrap();
        let mut m = Module::from_spec(&spec).unwrap();
        let (lx, mass) = (m.unit.params.lx_m, m.mass);
        // Closed: the rows one facet apart, and the facets' mass that of a
        // square sheet of side 2 Lx.
        assert_eq!(m.row_spacing(), lx);
        let square = mass * (2.0 * lx).powi(2) / 6.0;
        assert!((m.yaw_inertia() - square).abs() < 1e-12 * square);
        assert!((m.turning_lever() - lx / 2f64.sqrt()).abs() < 1e-15);
        // Open to 82°: each row has moved half the extension 2 Lx sin θa.
        m.tilt.theta_a = 82f64.to_radians();
        let spacing = lx * (1.0 + 2.0 * m.tilt.theta_a.sin());
        assert!((m.row_spacing() - spacing).abs() < 1e-15);
        assert!((m.turning_lever() - 0.5 * lx.hypot(spacing)).abs() < 1e-15);
        // The four facets (side Lx, a quarter of the mass each) at
        // (±Lx/2, ±spacing/2): about four times the closed inertia.
        let facets = 4.0 * 0.25 * mass * (lx * lx / 6.0 + 0.25 * (lx * lx + spacing * spacing));
        assert!((m.yaw_inertia() - facets).abs() < 1e-12 * facets);
        assert!((3.5..4.5).contains(&(m.yaw_inertia() / square)));
        assert_eq!(m.sheet().row_spacing, m.row_spacing());
    }
}
