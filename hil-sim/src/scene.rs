//! Scene files: which models a demonstration needs.
//!
//! A scene is a TOML file (the repository's `hil-sim/scenes/` holds one per
//! demonstration of the source study plus a coil-only scene). It names the
//! models to build, the field model, the fidelity of the unit dynamics, the
//! integrator and the time step, and gives the parameters of every model it
//! builds. Every parameter has a documented default, so a scene states only
//! what differs; unknown keys are refused so that a typo cannot silently fall
//! back to a default.
//!
//! ```toml
//! name = "crawl"
//! models = ["robot", "friction"]
//! field_model = "uniform"
//!
//! [[robot]]
//! preset = "ys"
//! ```
//!
//! Units follow the study: mm, mT, g, degrees, MPa; seconds for time.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::integrate::Integrator;

/// A sub-model a scene may build. Only the listed ones exist in the world.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Model {
    /// One or two kirigami modules with their tilt-angle dynamics, planar
    /// pose and rigid-body rotation (needs at least one `[[robot]]`).
    Robot,
    /// Ground contact with Coulomb friction on the feet: crawling in State \[0\].
    Friction,
    /// A water region with drag and paddles under the left disks.
    Water,
    /// A compliant channel wall that the unit's side beams push (stent).
    Wall,
    /// A cylinder on the ground that the snapping unit pushes.
    Cylinder,
}

/// Which field the world is told about at each robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FieldModel {
    /// The centre value of the coil pairs, the same everywhere.
    #[default]
    Uniform,
    /// The exact map of the coil geometry, evaluated at each robot's position.
    Exact,
}

impl From<FieldModel> for crate::coil::FieldModel {
    fn from(m: FieldModel) -> Self {
        match m {
            FieldModel::Uniform => crate::coil::FieldModel::Uniform,
            FieldModel::Exact => crate::coil::FieldModel::Exact,
        }
    }
}

/// The models adaptive stepping does not cover
/// ([`crate::robot::world::adaptive`]): their scenes keep fixed steps.
pub const NOT_STEPPED_ADAPTIVELY: [Model; 3] = [Model::Water, Model::Wall, Model::Cylinder];

/// How the unit's tilt angle is advanced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Fidelity {
    /// Inertia and damping of the tilt angle, integrated in time (the
    /// snap-through is a fast transient).
    #[default]
    Dynamic,
    /// The tilt angle follows the local energy minimum it is in; a snap is
    /// a jump to the other minimum when the current one disappears.
    QuasiStatic,
}

/// Magnetisation preset of a module.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// Symmetric about body Y: facets 1..4 along +X, -X, +X, -X; switched by body By.
    #[default]
    Ys,
    /// Symmetric about body X: facets 1..4 along -Y, +Y, -Y, +Y; switched by body Bx.
    Xs,
}

/// A stable state of the unit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum StableState {
    /// State \[0\], closed (`theta_a = 0`).
    #[default]
    #[serde(rename = "0")]
    Closed,
    /// State \[1\], open (the second energy minimum).
    #[serde(rename = "1")]
    Open,
}

/// Overrides of the kirigami unit's parameters (study units). Unset values
/// keep the unit model's defaults (the study's values, calibrated E).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnitOverrides {
    /// Beam length Le, mm.
    pub le_mm: Option<f64>,
    /// Facet side Lx, mm.
    pub lx_mm: Option<f64>,
    /// Hinge (slit) length Lc, mm.
    pub lc_mm: Option<f64>,
    /// Hinge width Lt, mm.
    pub lt_mm: Option<f64>,
    /// Unit height H, mm.
    pub h_mm: Option<f64>,
    /// Side beam width, mm.
    pub beam_width_mm: Option<f64>,
    /// Young's modulus, MPa.
    pub e_mpa: Option<f64>,
    /// Poisson's ratio.
    pub nu: Option<f64>,
    /// Disk magnetisation, A/m.
    pub m_a_per_m: Option<f64>,
    /// Disk volume, cm^3.
    pub v_cm3: Option<f64>,
}

/// The range each unit parameter a scene may set is taken in (key, least,
/// most), in the units of its key: wide enough for any kirigami unit a rig
/// of this size moves (lengths from 1 µm to 1 m, moduli from 1 Pa to
/// 1 TPa, magnetisations up to twice a sintered NdFeB magnet's), narrow
/// enough that a value far outside them (a slip of the exponent, 1e300) is
/// refused by name instead of stopping the robot model at its first step.
pub const UNIT_RANGES: [(&str, f64, f64); 9] = [
    ("le_mm", 1e-3, 1e3),
    ("lx_mm", 1e-3, 1e3),
    ("lc_mm", 1e-3, 1e3),
    ("lt_mm", 1e-3, 1e3),
    ("h_mm", 1e-3, 1e3),
    ("beam_width_mm", 1e-3, 1e3),
    ("e_mpa", 1e-6, 1e6),
    ("m_a_per_m", 1.0, 2.5e6),
    ("v_cm3", 1e-9, 1e3),
];

/// The range of the unit parameter `key` in [`UNIT_RANGES`] (every key a
/// scene may set is there).
fn unit_range(key: &str) -> (f64, f64) {
    UNIT_RANGES
        .iter()
        .find(|(k, ..)| *k == key)
        .map_or((f64::MIN_POSITIVE, f64::MAX), |&(_, lo, hi)| (lo, hi))
}

/// The range of a module's mass (g): 1 µg to 10 kg.
pub const MASS_RANGE_G: (f64, f64) = (1e-6, 1e4);

impl UnitOverrides {
    /// The first override out of its range, named by its key as the scene
    /// writes it (`unit.lt_mm`) with the value given: every length, the
    /// modulus, magnetisation and volume positive and within
    /// [`UNIT_RANGES`], Poisson's ratio in [0, 0.5).
    pub fn problem(&self) -> Option<String> {
        let given = [
            ("le_mm", self.le_mm),
            ("lx_mm", self.lx_mm),
            ("lc_mm", self.lc_mm),
            ("lt_mm", self.lt_mm),
            ("h_mm", self.h_mm),
            ("beam_width_mm", self.beam_width_mm),
            ("e_mpa", self.e_mpa),
            ("m_a_per_m", self.m_a_per_m),
            ("v_cm3", self.v_cm3),
        ];
        let show = crate::sweep::format_value;
        for (key, v) in given {
            let Some(v) = v else { continue };
            if !(v.is_finite() && v > 0.0) {
                return Some(format!("unit.{key} must be positive, got {}", show(v)));
            }
            let (lo, hi) = unit_range(key);
            if !(lo..=hi).contains(&v) {
                return Some(format!(
                    "unit.{key} = {} is outside the range the model is made for, {} to {}",
                    show(v),
                    show(lo),
                    show(hi)
                ));
            }
        }
        match self.nu {
            Some(nu) if !(0.0..0.5).contains(&nu) => {
                Some(format!("unit.nu must lie in [0, 0.5), got {}", show(nu)))
            }
            _ => None,
        }
    }
}

/// One kirigami module.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// A label used in samples and plots (defaults to the preset name).
    #[serde(default)]
    pub label: Option<String>,
    /// Magnetisation preset.
    #[serde(default)]
    pub preset: Preset,
    /// Magnetisation angle of disks 1..4 at `theta_a = 0`, degrees from body
    /// X; replaces the preset when given.
    #[serde(default)]
    pub disk_angles_deg: Option<[f64; 4]>,
    /// Initial position of the module's centre, mm (global x, y).
    #[serde(default)]
    pub position_mm: [f64; 2],
    /// Initial heading psi (body X from global x, counter-clockwise), degrees.
    #[serde(default)]
    pub heading_deg: f64,
    /// Initial stable state.
    #[serde(default)]
    pub state: StableState,
    /// Held in place: the pose does not change (the modules of the logic
    /// demonstration show their states on a fixed mount).
    #[serde(default)]
    pub pinned: bool,
    /// Mass of the module, g (the study's robot: 0.5 g).
    #[serde(default = "defaults::robot_mass_g")]
    pub mass_g: f64,
    /// Unit parameter overrides.
    #[serde(default)]
    pub unit: UnitOverrides,
}

/// Ground friction and foot geometry.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FrictionSpec {
    /// Coulomb friction coefficient of the feet on the ground.
    pub mu: f64,
    /// Slip velocity of the regularised Coulomb law, mm/s: below it friction
    /// grows linearly with velocity (stick), above it saturates (slip).
    pub slip_velocity_mm_s: f64,
    /// The sheet's in-plane inertia: the centre's velocity is a state that
    /// only the rows' friction accelerates (`m dv/dt = ΣF`), so a fast
    /// extension (a snap) moves the rows apart about a centre that keeps
    /// its momentum. Off, the sheet is massless in its plane: the friction
    /// forces balance at every instant (valid while the extension changes
    /// slower than friction can accelerate the body, `μ g`).
    pub inertia: bool,
}

impl Default for FrictionSpec {
    fn default() -> Self {
        FrictionSpec {
            mu: 0.4,
            slip_velocity_mm_s: 0.05,
            inertia: false,
        }
    }
}

/// Rigid-body rotation of a module on its support.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RotationSpec {
    /// Rotational drag, N m s per rad: the turn rate is torque over drag.
    pub drag_nms: f64,
}

impl Default for RotationSpec {
    fn default() -> Self {
        RotationSpec { drag_nms: 2.0e-4 }
    }
}

/// A rectangular water region with drag and paddles.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WaterSpec {
    /// Global x range of the water, mm.
    pub x_mm: [f64; 2],
    /// Global y range of the water, mm.
    pub y_mm: [f64; 2],
    /// Water density, kg/m^3.
    pub density_kg_m3: f64,
    /// Drag coefficient of the body moving in its plane.
    pub body_drag_coefficient: f64,
    /// Thickness of the sheet, mm: the height of the edge faces that the
    /// water's in-plane drag acts on (their lengths come from the unit's
    /// open geometry).
    pub sheet_thickness_mm: f64,
    /// Area of one paddle, mm^2.
    pub paddle_area_mm2: f64,
    /// Drag coefficient of a paddle moving flat-on.
    pub paddle_drag_coefficient: f64,
    /// Added mass of a paddle moving flat-on, over `density A^1.5` (A its
    /// area): 0.48 for a square plate in open water, 0 to leave it out.
    pub paddle_added_mass_coefficient: f64,
}

impl Default for WaterSpec {
    fn default() -> Self {
        WaterSpec {
            x_mm: [-60.0, 60.0],
            y_mm: [-40.0, 40.0],
            density_kg_m3: 1000.0,
            body_drag_coefficient: 1.2,
            // The study's 4 mm EVA sheet.
            sheet_thickness_mm: 4.0,
            paddle_area_mm2: 10.0 * 10.0,
            paddle_drag_coefficient: 1.2,
            // A square plate in open water (the disk of the same area).
            paddle_added_mass_coefficient: 0.48,
        }
    }
}

/// A compliant channel wall on both sides of body X.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WallSpec {
    /// Inner width of the unloaded channel, mm.
    pub rest_width_mm: f64,
    /// Width of the robot across the channel in State \[0\], mm (a snug fit
    /// when equal to the rest width).
    pub robot_width_mm: f64,
    /// Stiffness of the wall against widening, N/m (both sides in series).
    pub stiffness_n_per_m: f64,
    /// Force on each wall beyond which it widens permanently, mN
    /// (`inf`: a purely elastic wall). docs/robot-model.md "Stent".
    pub yield_force_mn: f64,
    /// Friction coefficient between the beams and the wall.
    pub mu: f64,
    /// Global y range of the channel, mm (the channel runs along global y).
    pub y_mm: [f64; 2],
}

impl Default for WallSpec {
    fn default() -> Self {
        WallSpec {
            rest_width_mm: 31.0,
            robot_width_mm: 31.0,
            stiffness_n_per_m: 5.0,
            yield_force_mn: 1.0,
            mu: 0.4,
            y_mm: [10.0, 60.0],
        }
    }
}

/// A cylinder lying on the ground, axis along global x, in front of the robot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CylinderSpec {
    /// Mass, g (the study: 3.5 g).
    pub mass_g: f64,
    /// Length, mm (the study: 25 mm).
    pub length_mm: f64,
    /// Diameter, mm.
    pub diameter_mm: f64,
    /// Gap between the robot's front row and the cylinder, mm (0: touching).
    pub gap_mm: f64,
    /// Sliding friction coefficient on the ground.
    pub mu: f64,
    /// Moment of inertia about the axis over `m r²` (0.5: solid).
    pub inertia_factor: f64,
    /// Rolling resistance coefficient (rolling resistance torque over
    /// `m g r`); docs/robot-model.md "Push".
    pub rolling_resistance: f64,
    /// Whether a fixed stop sits behind the robot's rear row (the robot
    /// braced against a wall), so the snap cannot push the robot back.
    pub backstop: bool,
}

impl Default for CylinderSpec {
    fn default() -> Self {
        CylinderSpec {
            mass_g: 3.5,
            length_mm: 25.0,
            diameter_mm: 25.0,
            gap_mm: 0.0,
            mu: 0.4,
            inertia_factor: 0.5,
            rolling_resistance: 0.02,
            backstop: false,
        }
    }
}

/// The control tick of the boards (Hz): the firmware's default.
pub const BOARD_TICK_HZ: u32 = helmsman_firmware::config::DEFAULT_TICK_HZ;

/// The slowest control tick a scene may ask for (Hz): the current loop's
/// 5 ms rise time is still five ticks, and the 10 ms sample ten.
pub const MIN_TICK_HZ: u32 = 1_000;

/// The shortest world step `dt_s` a scene may ask for, s: over a hundred
/// times finer than the finest step the benchmark's references take
/// (12.5 µs, an eighth of a 10 kHz tick), and already ten million steps per
/// simulated second. A shorter one resolves nothing the references do not,
/// and makes a run of a few seconds one that seems never to end.
pub const MIN_DT_S: f64 = 1e-7;

/// The largest scene file read, in bytes: a scene of two modules and every
/// object is a few kilobytes. It bounds the memory and the time a wrong
/// file (a log, a device) can take.
pub const MAX_SCENE_BYTES: u64 = 1 << 20;

/// A scene: the models a demonstration needs and their parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Scene name (the demonstration's name: `crawl`, `l-path`, ...).
    pub name: String,
    /// What the scene shows, for people.
    #[serde(default)]
    pub description: String,
    /// The sub-models to build.
    #[serde(default)]
    pub models: Vec<Model>,
    /// Field model the runtime evaluates at each robot.
    #[serde(default)]
    pub field_model: FieldModel,
    /// How the tilt angle is advanced.
    #[serde(default)]
    pub fidelity: Fidelity,
    /// Integrator of the tilt-angle dynamics (`{ method = "rk4" }` or
    /// `{ method = "sdirk2", max_dt = .. }`; default the stiff-stable SDIRK2).
    #[serde(default)]
    pub integrator: Integrator,
    /// World time step, s (of the fixed-step world; unused with
    /// `adaptive`): from [`MIN_DT_S`] to [`crate::robot::world::MAX_STEP_S`],
    /// and with `sdirk2` no longer than its `max_dt`.
    #[serde(default = "defaults::dt_s")]
    pub dt_s: f64,
    /// Step the world under error control instead of at `dt_s`
    /// ([`crate::robot::world::adaptive`]): `adaptive = { tol = 1e-4 }`.
    /// Covers modules on the ground at dynamic fidelity.
    #[serde(default)]
    pub adaptive: Option<AdaptiveSpec>,
    /// Control ticks per second of the simulated device (default the
    /// board's [`BOARD_TICK_HZ`]). Fewer ticks run the firmware core and the
    /// coil plant less often: faster, with currents sampled more coarsely.
    /// A multiple of 100 in [`MIN_TICK_HZ`]..=[`BOARD_TICK_HZ`], so that the
    /// 10 ms sample period is a whole number of ticks.
    #[serde(default = "defaults::tick_hz")]
    pub tick_hz: u32,
    /// The modules (at most two).
    #[serde(default)]
    pub robot: Vec<RobotSpec>,
    /// Ground friction (model `friction`).
    #[serde(default)]
    pub friction: FrictionSpec,
    /// Rigid-body rotation of the modules (model `robot`).
    #[serde(default)]
    pub rotation: RotationSpec,
    /// Water region (model `water`).
    #[serde(default)]
    pub water: WaterSpec,
    /// Channel wall (model `wall`).
    #[serde(default)]
    pub wall: WallSpec,
    /// Pushed cylinder (model `cylinder`).
    #[serde(default)]
    pub cylinder: CylinderSpec,
}

/// Error control of the adaptive world stepping.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptiveSpec {
    /// The method: `ros23` (the default) or `ros34pw2` (see
    /// [`crate::robot::world::adaptive::Pair`]).
    #[serde(default)]
    pub method: crate::robot::world::adaptive::Pair,
    /// Allowed local error per step, relative to each state's scale (see
    /// [`crate::robot::world::adaptive::Tolerance::tol`]).
    pub tol: f64,
    /// Longest step, s (default 0.01: the sample period).
    #[serde(default = "defaults::max_step_s")]
    pub max_step_s: f64,
}

/// Why a scene could not be read or built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// The file could not be read.
    // The underlying error is part of the message and deliberately not the
    // error's source: a report that prints the chain would show it twice.
    #[error("cannot read scene file {}: {error}", crate::cli::shown(path))]
    Io {
        /// The file.
        path: String,
        /// The underlying error.
        error: std::io::Error,
    },
    /// The file is larger than any scene ([`MAX_SCENE_BYTES`]).
    #[error(
        "cannot read scene file {}: it is larger than {} MiB, more than any scene; is it the right file?",
        crate::cli::shown(path),
        MAX_SCENE_BYTES >> 20
    )]
    TooLarge {
        /// The file.
        path: String,
    },
    /// The TOML does not describe a scene (syntax, unknown key, wrong type).
    /// The parser's message is the whole message (not a source, as above).
    #[error("invalid scene: {0}")]
    Parse(toml::de::Error),
    /// The scene is well-formed but inconsistent. The name is shown with
    /// its control characters escaped: it comes from the user's file.
    #[error("invalid scene `{}`: {reason}", crate::cli::shown(scene))]
    Invalid {
        /// Scene name.
        scene: String,
        /// What is wrong.
        reason: String,
    },
}

impl From<toml::de::Error> for SceneError {
    fn from(e: toml::de::Error) -> Self {
        SceneError::Parse(e)
    }
}

impl Scene {
    /// Parses and validates a scene from TOML text.
    pub fn from_toml(text: &str) -> Result<Scene, SceneError> {
        let scene: Scene = toml::from_str(text)?;
        scene.validate()?;
        Ok(scene)
    }

    /// Reads, parses and validates a scene file.
    pub fn from_file(path: &Path) -> Result<Scene, SceneError> {
        Scene::from_toml(&Scene::read_text(path)?)
    }

    /// Reads the text of a scene file (for a caller that fills in a
    /// template before parsing it): a file of more than [`MAX_SCENE_BYTES`]
    /// (a device, a log) is refused without being read to its end.
    pub fn read_text(path: &Path) -> Result<String, SceneError> {
        use std::io::Read as _;
        let io = |error| SceneError::Io {
            path: path.display().to_string(),
            error,
        };
        let mut text = String::new();
        std::fs::File::open(path)
            .and_then(|f| f.take(MAX_SCENE_BYTES + 1).read_to_string(&mut text))
            .map_err(io)?;
        if text.len() as u64 > MAX_SCENE_BYTES {
            return Err(SceneError::TooLarge {
                path: path.display().to_string(),
            });
        }
        Ok(text)
    }

    /// The scene with no robot: the default rig alone.
    pub fn coil_only() -> Scene {
        Scene {
            name: "coil-only".into(),
            description: "The default rig with no robot.".into(),
            models: Vec::new(),
            field_model: FieldModel::Uniform,
            fidelity: Fidelity::default(),
            integrator: Integrator::default(),
            dt_s: defaults::dt_s(),
            adaptive: None,
            tick_hz: BOARD_TICK_HZ,
            robot: Vec::new(),
            friction: FrictionSpec::default(),
            rotation: RotationSpec::default(),
            water: WaterSpec::default(),
            wall: WallSpec::default(),
            cylinder: CylinderSpec::default(),
        }
    }

    /// Whether the scene builds `model`.
    pub fn has(&self, model: Model) -> bool {
        self.models.contains(&model)
    }

    /// What is wrong with the world's step `dt_s` (and the integrator's
    /// largest step), if anything: it must lie in [`MIN_DT_S`] to
    /// [`crate::robot::world::MAX_STEP_S`], and with `sdirk2` be no longer
    /// than the step the method accepts, which it would otherwise refuse at
    /// the first step of a run. With `adaptive` the world takes its own steps
    /// and `dt_s` is unused, but still has to be a step.
    fn step_problem(&self) -> Option<String> {
        let max = crate::robot::world::MAX_STEP_S;
        let dt = self.dt_s;
        if !(dt.is_finite() && (MIN_DT_S..=max).contains(&dt)) {
            return Some(format!(
                "dt_s must lie in [{}, {max}] s, got {}",
                crate::sweep::format_value(MIN_DT_S),
                crate::sweep::format_value(dt)
            ));
        }
        if let Integrator::Sdirk2(m) = self.integrator {
            if !(m.max_dt.is_finite() && m.max_dt > 0.0 && m.max_dt <= max) {
                return Some(format!(
                    "integrator.max_dt must lie in (0, {max}] s, got {}",
                    crate::sweep::format_value(m.max_dt)
                ));
            }
            if self.adaptive.is_none() && dt > m.max_dt {
                return Some(format!(
                    "dt_s = {} s is longer than the sdirk2 integrator's largest step, integrator.max_dt = {} s",
                    crate::sweep::format_value(dt),
                    crate::sweep::format_value(m.max_dt)
                ));
            }
        }
        None
    }

    /// Checks the scene for consistency: models that need a robot have one,
    /// at most two modules, positive step and physical parameters.
    pub fn validate(&self) -> Result<(), SceneError> {
        let bad = |reason: String| {
            Err(SceneError::Invalid {
                scene: self.name.clone(),
                reason,
            })
        };
        if let Some(reason) = self.step_problem() {
            return bad(reason);
        }
        if !(MIN_TICK_HZ..=BOARD_TICK_HZ).contains(&self.tick_hz) || self.tick_hz % 100 != 0 {
            return bad(format!(
                "tick_hz must be a multiple of 100 from {MIN_TICK_HZ} to {BOARD_TICK_HZ}, got {}",
                self.tick_hz
            ));
        }
        if let Some(a) = self.adaptive {
            if !(a.tol.is_finite() && a.tol > 0.0 && a.tol < 1.0) {
                return bad(format!("adaptive.tol must be in (0, 1), got {}", a.tol));
            }
            let max = crate::robot::world::MAX_STEP_S;
            if !(a.max_step_s.is_finite() && a.max_step_s > 0.0 && a.max_step_s <= max) {
                return bad(format!(
                    "adaptive.max_step_s must be in (0, {max}] s, got {}",
                    a.max_step_s
                ));
            }
            if self.fidelity != Fidelity::Dynamic {
                return bad("adaptive stepping needs fidelity `dynamic`".into());
            }
            for m in NOT_STEPPED_ADAPTIVELY {
                if self.has(m) {
                    return bad(format!("adaptive stepping does not model `{m:?}`"));
                }
            }
        }
        let needs_robot = [Model::Friction, Model::Water, Model::Wall, Model::Cylinder];
        if !self.has(Model::Robot) {
            if !self.robot.is_empty() {
                return bad("[[robot]] given but model `robot` not listed".into());
            }
            if let Some(m) = needs_robot.iter().find(|m| self.has(**m)) {
                return bad(format!("model `{m:?}` needs model `robot`"));
            }
        } else if self.robot.is_empty() || self.robot.len() > 2 {
            return bad(format!(
                "model `robot` needs one or two [[robot]] modules, got {}",
                self.robot.len()
            ));
        }
        for (i, r) in self.robot.iter().enumerate() {
            if !(r.mass_g.is_finite() && r.mass_g > 0.0) {
                return bad(format!("robot {i}: mass_g must be positive"));
            }
            let (lo, hi) = MASS_RANGE_G;
            if !(lo..=hi).contains(&r.mass_g) {
                let show = crate::sweep::format_value;
                return bad(format!(
                    "robot {i}: mass_g = {} is outside the range the model is made for, {} to {} g",
                    show(r.mass_g),
                    show(lo),
                    show(hi)
                ));
            }
            let finite = r.position_mm.iter().all(|v| v.is_finite()) && r.heading_deg.is_finite();
            if !finite {
                return bad(format!("robot {i}: position and heading must be finite"));
            }
            if let Some(reason) = r.unit.problem() {
                return bad(format!("robot {i}: {reason}"));
            }
        }
        let positive = [
            (
                "friction.slip_velocity_mm_s",
                self.friction.slip_velocity_mm_s,
            ),
            ("rotation.drag_nms", self.rotation.drag_nms),
            ("water.density_kg_m3", self.water.density_kg_m3),
            ("wall.rest_width_mm", self.wall.rest_width_mm),
            ("wall.robot_width_mm", self.wall.robot_width_mm),
            ("cylinder.mass_g", self.cylinder.mass_g),
            ("cylinder.length_mm", self.cylinder.length_mm),
            ("cylinder.diameter_mm", self.cylinder.diameter_mm),
            ("cylinder.inertia_factor", self.cylinder.inertia_factor),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!("{name} must be positive, got {v}"));
            }
        }
        let non_negative = [
            ("friction.mu", self.friction.mu),
            (
                "water.body_drag_coefficient",
                self.water.body_drag_coefficient,
            ),
            ("water.sheet_thickness_mm", self.water.sheet_thickness_mm),
            ("water.paddle_area_mm2", self.water.paddle_area_mm2),
            (
                "water.paddle_drag_coefficient",
                self.water.paddle_drag_coefficient,
            ),
            (
                "water.paddle_added_mass_coefficient",
                self.water.paddle_added_mass_coefficient,
            ),
            ("wall.stiffness_n_per_m", self.wall.stiffness_n_per_m),
            ("wall.mu", self.wall.mu),
            ("cylinder.gap_mm", self.cylinder.gap_mm),
            ("cylinder.mu", self.cylinder.mu),
            (
                "cylinder.rolling_resistance",
                self.cylinder.rolling_resistance,
            ),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return bad(format!("{name} must be zero or positive, got {v}"));
            }
        }
        let f = self.wall.yield_force_mn;
        if f.is_nan() || f <= 0.0 {
            return bad(format!(
                "wall.yield_force_mn must be positive (inf for an elastic wall), got {f}"
            ));
        }
        let ordered = [
            ("water.x_mm", self.water.x_mm),
            ("water.y_mm", self.water.y_mm),
            ("wall.y_mm", self.wall.y_mm),
        ];
        for (name, [a, b]) in ordered {
            if !(a.is_finite() && b.is_finite() && a < b) {
                return bad(format!(
                    "{name} must be an increasing range, got [{a}, {b}]"
                ));
            }
        }
        Ok(())
    }
}

/// Default values that serde needs as functions.
mod defaults {
    /// The study's robot: 0.5 g.
    pub fn robot_mass_g() -> f64 {
        0.5
    }

    /// A tenth of a millisecond: resolves the snap-through and the 2 Hz gaits.
    pub fn dt_s() -> f64 {
        1.0e-4
    }

    /// The board's control tick.
    pub fn tick_hz() -> u32 {
        super::BOARD_TICK_HZ
    }

    /// The longest adaptive step: one sample period.
    pub fn max_step_s() -> f64 {
        1.0e-2
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimal_scene_takes_defaults() {
        let s = Scene::from_toml(
            "name = \"crawl\"\nmodels = [\"robot\", \"friction\"]\n[[robot]]\npreset = \"ys\"\n",
        )
        .unwrap();
        assert_eq!(s.robot.len(), 1);
        assert_eq!(s.robot[0].state, StableState::Closed);
        assert_eq!(s.field_model, FieldModel::Uniform);
        assert_eq!(s.friction, FrictionSpec::default());
        assert!(s.has(Model::Friction) && !s.has(Model::Water));
    }

    #[test]
    fn unknown_keys_and_inconsistent_scenes_are_refused() {
        assert!(matches!(
            Scene::from_toml("name = \"x\"\nmodles = []\n"),
            Err(SceneError::Parse(_))
        ));
        assert!(matches!(
            Scene::from_toml("name = \"x\"\nmodels = [\"friction\"]\n"),
            Err(SceneError::Invalid { .. })
        ));
        assert!(matches!(
            Scene::from_toml("name = \"x\"\nmodels = [\"robot\"]\n"),
            Err(SceneError::Invalid { .. })
        ));
        assert!(matches!(
            Scene::from_toml("name = \"x\"\ndt_s = 0.0\n"),
            Err(SceneError::Invalid { .. })
        ));
        // A parse error's message holds the parser's text once: it is not
        // also the error's source, which a report would print again.
        let e = Scene::from_toml("name = \"x\"\nheading = 1\n").unwrap_err();
        assert!(e.to_string().contains("unknown field `heading`"), "{e}");
        assert!(std::error::Error::source(&e).is_none());
        let three = "name = \"x\"\nmodels = [\"robot\"]\n[[robot]]\n[[robot]]\n[[robot]]\n";
        assert!(matches!(
            Scene::from_toml(three),
            Err(SceneError::Invalid { .. })
        ));
    }

    #[test]
    fn adaptive_stepping_is_checked_and_names_what_is_wrong() {
        let base = "name = \"a\"\nmodels = [\"robot\", \"friction\"]\n";
        let with = |extra: &str| Scene::from_toml(&format!("{base}{extra}\n[[robot]]\n"));
        let s = with("adaptive = { tol = 1e-4 }").unwrap();
        assert_eq!(
            s.adaptive,
            Some(AdaptiveSpec {
                method: crate::robot::world::adaptive::Pair::Ros23,
                tol: 1e-4,
                max_step_s: 1e-2
            })
        );
        let s = with("adaptive = { method = \"ros34pw2\", tol = 1e-8 }").unwrap();
        assert_eq!(
            s.adaptive.map(|a| a.method),
            Some(crate::robot::world::adaptive::Pair::Ros34pw2)
        );
        for (extra, says) in [
            ("adaptive = { tol = 0.0 }", "adaptive.tol"),
            ("adaptive = { tol = nan }", "adaptive.tol"),
            (
                "adaptive = { tol = 1e-4, max_step_s = 2.0 }",
                "adaptive.max_step_s",
            ),
            (
                "adaptive = { method = \"rk45\", tol = 1e-4 }",
                "unknown variant `rk45`",
            ),
            (
                "adaptive = { tol = 1e-4 }\nfidelity = \"quasi-static\"",
                "fidelity `dynamic`",
            ),
        ] {
            let e = with(extra).unwrap_err().to_string();
            assert!(e.contains(says), "{extra}: {e}");
        }
        let water =
            "name = \"w\"\nmodels = [\"robot\", \"water\"]\nadaptive = { tol = 1e-4 }\n[[robot]]\n";
        let e = Scene::from_toml(water).unwrap_err().to_string();
        assert!(e.contains("does not model `Water`"), "{e}");
        assert!(matches!(
            with("adaptive = { tol = 1e-4, step = 1 }"),
            Err(SceneError::Parse(_))
        ));
    }

    #[test]
    fn stable_state_reads_as_the_studys_brackets() {
        let s = Scene::from_toml(
            "name = \"r\"\nmodels = [\"robot\"]\n[[robot]]\nstate = \"1\"\nheading_deg = 90\n",
        )
        .unwrap();
        assert_eq!(s.robot[0].state, StableState::Open);
        assert_eq!(s.robot[0].heading_deg, 90.0);
    }

    #[test]
    fn every_shipped_scene_parses() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
        let mut names = Vec::new();
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().and_then(|e| e.to_str()) == Some("toml") {
                let scene = Scene::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
                let stem = path.file_stem().unwrap().to_str().unwrap().to_string();
                assert_eq!(scene.name, stem, "{}", path.display());
                names.push(stem);
            }
        }
        names.sort();
        for want in [
            "coil-only",
            "crawl",
            "l-path",
            "logic",
            "push",
            "rotate",
            "stent",
            "swim",
            "switching",
        ] {
            assert!(names.iter().any(|n| n == want), "missing scene {want}");
        }
    }

    #[test]
    fn the_world_step_is_checked_against_the_range_the_world_accepts() {
        let base = "name = \"t\"\nmodels = [\"robot\"]\n[[robot]]\n";
        let with = |extra: &str| Scene::from_toml(&format!("{extra}\n{base}"));
        for ok in [
            "dt_s = 1e-7",
            "dt_s = 1e-2",
            "dt_s = 0.5\nintegrator = { method = \"rk4\" }",
        ] {
            with(ok).unwrap_or_else(|e| panic!("{ok}: {e}"));
        }
        for (bad, says) in [
            ("dt_s = 1e6", "dt_s must lie in [1e-7, 1] s, got 1000000"),
            ("dt_s = 1e-12", "dt_s must lie in [1e-7, 1] s, got 1e-12"),
            ("dt_s = 0.0", "got 0"),
            ("dt_s = nan", "got NaN"),
            ("dt_s = 2.0\nintegrator = { method = \"rk4\" }", "got 2"),
            (
                "dt_s = 0.5",
                "dt_s = 0.5 s is longer than the sdirk2 integrator's largest step, integrator.max_dt = 0.01 s",
            ),
            (
                "integrator = { method = \"sdirk2\", max_dt = -1.0 }",
                "integrator.max_dt must lie in (0, 1] s, got -1",
            ),
        ] {
            let e = with(bad).unwrap_err().to_string();
            assert!(e.contains(says), "{bad}: {e}");
        }
        // A unit override out of its range is named by its key.
        let e = Scene::from_toml(&format!("{base}unit = {{ lt_mm = -1.0 }}\n"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("robot 0: unit.lt_mm must be positive, got -1"),
            "{e}"
        );
        // So is one positive but far outside what the model is made for,
        // and a mass likewise; the ends of the ranges are taken.
        for (extra, says) in [
            (
                "unit = { e_mpa = 1e300 }",
                "robot 0: unit.e_mpa = 1e300 is outside the range the model is made for, 0.000001 to 1000000",
            ),
            (
                "unit = { lx_mm = 1e-300 }",
                "robot 0: unit.lx_mm = 1e-300 is outside the range",
            ),
            (
                "unit = { m_a_per_m = 3e6 }",
                "robot 0: unit.m_a_per_m = 3000000 is outside the range",
            ),
            (
                "mass_g = 1e-300",
                "robot 0: mass_g = 1e-300 is outside the range the model is made for, 0.000001 to 10000 g",
            ),
        ] {
            let e = Scene::from_toml(&format!("{base}{extra}\n"))
                .unwrap_err()
                .to_string();
            assert!(e.contains(says), "{extra}: {e}");
        }
        for (key, lo, hi) in UNIT_RANGES {
            // Just past either end, refused by this key's own range.
            for v in [lo / 2.0, hi * 2.0] {
                let e = Scene::from_toml(&format!("{base}unit = {{ {key} = {v:e} }}\n"))
                    .unwrap_err()
                    .to_string();
                assert!(e.contains(&format!("unit.{key} = ")), "{key} = {v}: {e}");
                assert!(e.contains("outside the range"), "{key} = {v}: {e}");
            }
            for v in [lo, hi] {
                Scene::from_toml(&format!("{base}unit = {{ {key} = {v:e} }}\n"))
                    .map(|_| ())
                    .or_else(|e| {
                        // Other checks may refuse an extreme geometry (a
                        // slit longer than its facet), but not by range.
                        let e = e.to_string();
                        assert!(!e.contains("outside the range"), "{key} = {v}: {e}");
                        Ok::<(), ()>(())
                    })
                    .unwrap();
            }
        }
        // With adaptive stepping `dt_s` is unused: only its range counts.
        with("dt_s = 0.5\nadaptive = { tol = 1e-4 }").unwrap();
    }

    #[test]
    fn the_control_tick_is_checked() {
        let base = "name = \"t\"\n";
        assert_eq!(Scene::from_toml(base).unwrap().tick_hz, BOARD_TICK_HZ);
        for ok in [1_000, 2_500, 10_000] {
            let s = Scene::from_toml(&format!("{base}tick_hz = {ok}\n")).unwrap();
            assert_eq!(s.tick_hz, ok);
        }
        for bad in [0, 999, 1_050, 10_100, 50_000] {
            let e = Scene::from_toml(&format!("{base}tick_hz = {bad}\n")).unwrap_err();
            assert!(e.to_string().contains("tick_hz"), "{bad}: {e}");
        }
    }
}
