//! The node's declared parameters: one table shared by `cloth_node` and `cloth_replay`.
//!
//! [`specs`] declares every physics, garment, body, input and demo setting with its type,
//! default, unit (in the description) and range, so `ros2 param describe` and rqt_reconfigure
//! show them. [`node_config`] maps a full set of values to what the executables run
//! ([`NodeConfig`]: the [`DriverConfig`], the skeleton input and the demo dancer), checking it
//! with the engine's own validation, so the reason for a refusal names the parameter and its
//! allowed range. [`store`] is a [`ParameterStore`] with [`validate`] installed: a refused set
//! changes nothing.
//!
//! `cloth.material` is a preset, not a live link: choosing a material writes its stiffnesses
//! and mass (for the garment's area) into the `cloth.*` parameters ([`material_values`]); at
//! start-up a `cloth.*` value given explicitly wins over the material ([`apply_startup`]).
//!
//! Nothing here touches DDS: the store is plain data.

use std::collections::HashSet;

use crate::app::driver::{Driver, DriverConfig};
use crate::app::texture::{Texture, TextureError};
use crate::ros::dds::parameters::{
    ParameterError, ParameterSpec, ParameterStore, ParameterValue, ParameterValues,
};
use crate::sim::material::Material;
use crate::sim::params::{ClothParams, CollisionParams, Integrator, SimParams, WindParams};
use crate::sim::self_contact::SelfCollision;
use crate::sim::{BodyModel, Cloth, GarmentSpec, PauSpec, Real, TiLeafSpec, TubeGeometry};
use crate::skeleton::bvh::{BvhOptions, Units, UpAxis};
use crate::skeleton::demo::{HulaDancer, HulaDancerParams};
use crate::skeleton::filter::FilterParams;
use crate::skeleton::naming::{FrameNaming, NamingError, Preset};

/// The parameters INTERFACE.md promises every user and test (a subset of [`specs`]).
pub const INTERFACE_PARAMETERS: [&str; 16] = [
    "integrator",
    "sim.rate_hz",
    "sim.dt",
    "cloth.stretch_stiffness",
    "cloth.shear_stiffness",
    "cloth.bend_stiffness",
    "cloth.mass",
    "cloth.damping",
    "collision.stiffness",
    "collision.damping",
    "collision.friction",
    "skeleton.source",
    "skeleton.fixed_frame",
    "skeleton.frame_prefix",
    "skeleton.frame_suffix",
    "skeleton.preset",
];

/// Value of `cloth.material` that applies no preset.
pub const CUSTOM_MATERIAL: &str = "custom";

/// Where the skeleton comes from (`skeleton.source`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SkeletonSource {
    /// The built-in hula dancer, driven by the clock (and published on `/tf`).
    Demo,
    /// Joint frames on `/tf` and `/tf_static`.
    Tf,
    /// `cloth_sim/msg/Skeleton` on `skeleton.topic`.
    Topic,
    /// A BVH file (`skeleton.bvh_file`) played in a loop at its frame rate (and on `/tf`).
    Bvh,
}

impl SkeletonSource {
    /// Every source.
    pub const ALL: [SkeletonSource; 4] = [
        SkeletonSource::Demo,
        SkeletonSource::Tf,
        SkeletonSource::Topic,
        SkeletonSource::Bvh,
    ];

    /// The parameter value.
    pub const fn name(self) -> &'static str {
        match self {
            SkeletonSource::Demo => "demo",
            SkeletonSource::Tf => "tf",
            SkeletonSource::Topic => "topic",
            SkeletonSource::Bvh => "bvh",
        }
    }

    /// Parses a parameter value.
    pub fn from_name(name: &str) -> Option<SkeletonSource> {
        SkeletonSource::ALL.into_iter().find(|s| s.name() == name)
    }
}

/// The skeleton input.
#[derive(Clone, Debug, PartialEq)]
pub struct SkeletonConfig {
    /// Which input drives the body.
    pub source: SkeletonSource,
    /// Frame everything is expressed and stamped in (`skeleton.fixed_frame`).
    pub fixed_frame: String,
    /// TF frame names of the joints (preset, prefix, suffix, body id).
    pub naming: FrameNaming,
    /// `skeleton.frame_prefix`, kept for the demo's own frame names.
    pub frame_prefix: String,
    /// `skeleton.frame_suffix`.
    pub frame_suffix: String,
    /// Topic of `cloth_sim/msg/Skeleton` (`skeleton.topic`, relative to the node's namespace).
    pub topic: String,
    /// `skeleton.bvh_file` (empty: none).
    pub bvh_file: String,
    /// How a BVH file is read (`skeleton.bvh_units`, `skeleton.bvh_up`).
    pub bvh: BvhOptions,
}

/// The demo dancer.
#[derive(Clone, Debug, PartialEq)]
pub struct DemoConfig {
    /// The dancer's settings (checked by [`HulaDancer::new`]).
    pub dancer: HulaDancerParams,
    /// Publish the dancer's joints on `/tf`.
    pub publish_tf: bool,
}

/// Everything the executables take from the parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeConfig {
    /// The simulation, garment, body, rate and input filter.
    pub driver: DriverConfig,
    /// The skeleton input.
    pub skeleton: SkeletonConfig,
    /// The demo dancer.
    pub demo: DemoConfig,
    /// `use_sim_time`: "now" is the newest `/clock` message instead of the system clock.
    pub use_sim_time: bool,
    /// The mesh's print (`garment.texture`), checked to load.
    pub texture: TextureChoice,
}

/// A shortest-decimal f64 of an f32 default, so `ros2 param get` shows `0.05`, not
/// `0.05000000074505806`.
fn dec(x: f32) -> f64 {
    x.to_string().parse().unwrap_or(x as f64)
}

/// The filter thresholds: parameter name, field name in [`FilterParams`], description.
const FILTER_NAMES: [(&str, &str); 10] = [
    ("skeleton.min_confidence", "min_confidence"),
    ("skeleton.max_coordinate", "max_coordinate_m"),
    ("skeleton.max_joint_speed", "max_joint_speed_mps"),
    ("skeleton.teleport_distance", "teleport_distance_m"),
    ("skeleton.teleport_speed", "teleport_speed_mps"),
    (
        "skeleton.teleport_confirm_samples",
        "teleport_confirm_samples",
    ),
    ("skeleton.loop_backward", "loop_backward_s"),
    ("skeleton.max_gap", "max_gap_s"),
    ("skeleton.max_hold", "max_hold_s"),
    ("skeleton.log_interval", "log_interval_s"),
];

/// The demo settings: parameter name, field name in [`HulaDancerParams`].
const DEMO_NAMES: [(&str, &str); 11] = [
    ("demo.height", "height_m"),
    ("demo.tempo_bpm", "tempo_bpm"),
    ("demo.crouch", "crouch_m"),
    ("demo.step", "step_m"),
    ("demo.sway", "sway_m"),
    ("demo.ami_radius", "ami_radius_m"),
    ("demo.uwehe_heel", "uwehe_heel_deg"),
    ("demo.intro_beats", "intro_beats"),
    ("demo.origin_x", "origin_xy_m"),
    ("demo.origin_y", "origin_xy_m"),
    ("demo.yaw", "yaw_rad"),
];

/// Every declared parameter of the node, defaults from the engine's own defaults.
/// What a row of [`specs`] allows besides its type.
enum Allowed<'a> {
    /// Any value of the type.
    Any,
    /// A double in `[from, to]`, continuous.
    Floats(f64, f64),
    /// A double in `[from, to]` with a further constraint in words.
    FloatsAnd(f64, f64, &'a str),
    /// An integer in `[from, to]`.
    Ints(i64, i64),
    /// One of these strings.
    OneOf(&'a [&'a str]),
    /// A constraint in words only (checked in [`node_config`]).
    Said(&'a str),
    /// Any value, set at start-up only (not over the services).
    StartUpOnly,
}

/// One row of the table: the spec of `name`.
fn row(
    name: &str,
    default: impl Into<ParameterValue>,
    allowed: Allowed,
    description: &str,
) -> ParameterSpec {
    let spec = ParameterSpec::new(name, default, description);
    match allowed {
        Allowed::Any => spec,
        Allowed::Floats(from, to) => spec.float_range(from, to, 0.0),
        Allowed::FloatsAnd(from, to, text) => spec.float_range(from, to, 0.0).constraints(text),
        Allowed::Ints(from, to) => spec.integer_range(from, to, 1),
        Allowed::OneOf(choices) => spec.choices(choices),
        Allowed::Said(text) => spec.constraints(text),
        Allowed::StartUpOnly => spec.read_only(),
    }
}

/// Every declared parameter of the node, defaults from the engine's own defaults: one row a
/// parameter (name, default, what is allowed, description with the unit).
#[rustfmt::skip]
pub fn specs() -> Vec<ParameterSpec> {
    use Allowed::*;
    let sim = SimParams::default();
    let cloth = ClothParams::default();
    let col = CollisionParams::default();
    let wind = WindParams::default();
    let skirt = crate::sim::SkirtSpec::default();
    let pau = PauSpec::default();
    let leaf = TiLeafSpec::default();
    let self_choices: Vec<&str> = SelfCollision::ALL.iter().map(|c| c.name()).collect();
    let filter = FilterParams::default();
    let demo = HulaDancerParams::default();
    let driver = DriverConfig::default();
    let integrators: Vec<&str> = Integrator::ALL.iter().map(|i| i.name()).collect();
    let mut materials = vec![CUSTOM_MATERIAL];
    materials.extend(Material::names());
    let presets: Vec<&str> = Preset::ALL.iter().map(|p| p.name()).collect();
    let sources: Vec<&str> = SkeletonSource::ALL.iter().map(|s| s.name()).collect();
    vec![
        // Time integration.
        row("integrator", sim.integrator.name(), OneOf(&integrators),
            "Time integrator: fb_euler (symplectic Euler, default), euler (explicit, the unstable \
             baseline), rk4 (Runge-Kutta 4), implicit_euler (Baraff-Witkin), fast_implicit \
             (local/global backward Euler, one substep per frame)"),
        row("sim.rate_hz", driver.rate_hz, Floats(1.0, 1000.0),
            "Frames simulated and published per second of skeleton time [Hz]"),
        row("sim.dt", dec(sim.dt), Floats(0.0, 0.05),
            "Substep [s]; 0 = chosen each frame from the stability bound times sim.safety \
             (fast_implicit: one per 1/60 s, up to 4 for fast limbs); a fixed value above an \
             explicit integrator's bound is refused"),
        row("sim.safety", dec(sim.safety), FloatsAnd(0.0, 1.0, "greater than 0"),
            "Fraction of the stability bound used when sim.dt = 0 (0, 1]"),
        row("sim.max_substeps", sim.max_substeps as i64, Ints(1, 100_000),
            "Largest number of substeps in one frame (a guard for huge frame gaps)"),
        row("sim.gravity", sim.gravity.iter().map(|&g| dec(g)).collect::<Vec<f64>>(),
            Said("three components, each in [-100, 100]"),
            "Gravity (x, y, z) in skeleton.fixed_frame [m/s^2]"),
        row("sim.threads", sim.threads as i64, Ints(0, 64),
            "Most worker threads of the force evaluation (0 = from the particle count, 1 = none; \
             each thread gets at least 4096 particles; results are bit-identical for every count)"),
        row("sim.cull_capsules", sim.cull_capsules, Any,
            "Leave out body capsules that cannot reach the garment this frame (speed only)"),
        row("sim.broad_phase", sim.broad_phase, Any,
            "Test particle-capsule pairs only where their bounding boxes meet (speed only)"),
        // Cloth.
        row("cloth.material", CUSTOM_MATERIAL, OneOf(&materials),
            "Fabric preset: setting it writes the fabric's stretch, shear and bend stiffness and \
             its mass for the garment's area into cloth.*; custom = keep cloth.* as they are"),
        row("cloth.stretch_stiffness", dec(cloth.stretch_stiffness), Floats(0.0, 1e6),
            "Tensile stiffness per unit width [N/m] (warp and weft springs)"),
        row("cloth.shear_stiffness", dec(cloth.shear_stiffness), Floats(0.0, 1e6),
            "Shear stiffness per unit width [N/m] (diagonal springs)"),
        row("cloth.bend_stiffness", dec(cloth.bend_stiffness), Floats(0.0, 1e6),
            "Bending stiffness per unit width [N/m] (two-apart springs)"),
        row("cloth.mass", dec(cloth.mass), FloatsAnd(0.0, 100.0, "greater than 0"),
            "Total mass of the garment [kg], spread over the particles by area"),
        row("cloth.damping", dec(cloth.damping), Floats(0.0, 2.0),
            "Damping ratio of every spring's dashpot (0 = none, 1 = critical)"),
        row("cloth.air_drag", dec(cloth.air_drag), Floats(0.0, 100.0),
            "Linear air drag per unit area [N*s/m^3]"),
        row("cloth.self_collision", cloth.self_collision.name(), OneOf(&self_choices),
            "Particle-particle contact between the garment's layers and leaves: auto (on for a \
             layered pau and ti leaves, off for a single tube), on, off"),
        row("cloth.self_distance", dec(cloth.self_distance), Floats(0.001, 0.1),
            "Distance the cloth keeps between its own layers when self-collision is on [m]; at \
             most garment.layer_spacing"),
        // Contact.
        row("collision.stiffness", dec(col.stiffness), Floats(0.0, 1e7),
            "Penalty stiffness of the body contact, per particle [N/m]"),
        row("collision.damping", dec(col.damping), Floats(0.0, 2.0),
            "Normal damping ratio of the contact (relative to 2*sqrt(k*m))"),
        row("collision.friction", dec(col.friction), Floats(0.0, 2.0),
            "Coulomb friction coefficient between cloth and body"),
        row("collision.thickness", dec(col.thickness), Floats(0.0, 0.1),
            "Particle radius: half the cloth's thickness plus a skin [m]"),
        // On for the node (real mocap needs it); the engine's own default is off.
        row("collision.projection", true, Any,
            "After each substep move cloth deeper than half of collision.thickness back out of the \
             body (trunk and legs win when an arm pinches it)"),
        // Body.
        row("body.radius_scale", dec(col.radius_scale), Floats(0.1, 3.0),
            "Scale of every body capsule radius"),
        row("body.fit", if driver.fit { "auto" } else { "off" }, OneOf(&["auto", "off"]),
            "auto: the capsule radii and the garment's waist follow the performer's size (height \
             from the leg length on the first pose, reference 1.65 m); off: as in body.file"),
        row("body.file", "", Any,
            "Body model JSON (bones as capsules between joints, see config/body_adult.json); empty \
             = the shipped adult"),
        // Garment (a change rebuilds the cloth on the current pose).
        row("garment.type", "skirt", OneOf(&GARMENT_TYPES),
            "Garment: skirt (a tube), pau (gathered, garment.fullness, 1-3 garment.layers), \
             ti_leaf (garment.strips leaves from a band) (a change rebuilds the cloth)"),
        row("garment.fullness", dec(pau.fullness), Floats(1.0, 6.0),
            "pau: fabric width over the (inner) waist circumference, every layer cut as wide \
             (gathered onto the waist)"),
        row("garment.layers", pau.layers as i64, Ints(1, 3),
            "pau: layers of fabric, inner to outer"),
        row("garment.layer_spacing", dec(pau.layer_spacing), Floats(0.005, 0.2),
            "pau: radial distance between neighbouring layers [m]"),
        row("garment.strips", leaf.strips as i64, Ints(1, 512),
            "ti_leaf: leaves around the band (they must fit side by side on the waist)"),
        row("garment.strip_width", dec(leaf.strip_width), Floats(0.005, 0.5),
            "ti_leaf: width of one leaf [m]"),
        row("garment.texture", "", Any,
            "Print on the mesh's vertex colours: a PNG file, hula (the built-in print), none (one \
             colour); empty = the garment's own (hula for pau, none otherwise)"),
        row("garment.columns", skirt.columns as i64, Ints(3, 1024),
            "Skirt particles around the waist (a change rebuilds the cloth)"),
        row("garment.rows", skirt.rows as i64, Ints(2, 1024),
            "Skirt rows from waist to hem, waist ring included (a change rebuilds the cloth)"),
        row("garment.waist_radius", dec(skirt.tube.waist_radius), Floats(0.01, 1.0),
            "Waist radius [m] (a change rebuilds the cloth)"),
        row("garment.hem_radius", dec(skirt.tube.hem_radius),
            FloatsAnd(0.01, 2.0, "|hem_radius - waist_radius| < length"),
            "Hem radius [m], larger than the waist flares (a change rebuilds the cloth)"),
        row("garment.length", dec(skirt.tube.length), Floats(0.02, 2.0),
            "Length from waist to hem along the cloth [m] (a change rebuilds the cloth)"),
        row("garment.waist_height", dec(skirt.tube.waist_height), Floats(-0.5, 0.5),
            "Height of the waist ring above the pelvis joint [m] (a change rebuilds the cloth)"),
        // Wind (the paper's eq. 1).
        row("wind.strength", dec(wind.strength), Floats(0.0, 1000.0),
            "Wind pressure amplitude [N/m^2] (0 = no wind)"),
        row("wind.direction", dec(wind.direction), Floats(-100.0, 100.0),
            "Wind direction in the horizontal plane, from +x [rad]"),
        row("wind.frequency", dec(wind.frequency), Floats(0.0, 100.0), "Gust frequency [Hz]"),
        row("wind.phase", dec(wind.phase), Floats(-100.0, 100.0), "Gust phase at t = 0 [rad]"),
        // Skeleton input.
        row("skeleton.source", SkeletonSource::Demo.name(), OneOf(&sources),
            "Skeleton input: demo (built-in hula dancer, also on /tf), tf (/tf and /tf_static), \
             topic (cloth_sim/msg/Skeleton on skeleton.topic), bvh (skeleton.bvh_file in a loop at \
             its frame rate, also on /tf)"),
        row("skeleton.bvh_file", "", Any,
            "BVH file for skeleton.source = bvh (joints named by skeleton.preset; auto or a preset \
             the file lacks: the preset whose names it has)"),
        row("skeleton.bvh_units", "auto", OneOf(&["auto", "m", "cm", "inch", "cmu"]),
            "Length unit of skeleton.bvh_file: auto (the rest skeleton closest to 1.7 m tall), m, \
             cm, inch, cmu (1/0.45 inch)"),
        row("skeleton.bvh_up", "y", OneOf(&["y", "z"]),
            "Up axis of skeleton.bvh_file: y (Y up, Z forward) or z (Z up, Y forward)"),
        row("skeleton.fixed_frame", "world",
            Said("a tf2 frame name: not empty, no whitespace, no leading '/'"),
            "Frame the joints are composed into and the outputs are stamped in"),
        row("skeleton.frame_prefix", "", Any,
            "Prefix of every joint frame name on /tf (also of the demo's published frames)"),
        row("skeleton.frame_suffix", "", Any,
            "Suffix of every joint frame name on /tf (also of the demo's published frames)"),
        row("skeleton.preset", Preset::Canonical.name(), OneOf(&presets),
            "Joint frame naming: canonical (the joint names), ros4hri (REP-155 body_<id> tree, \
             needs skeleton.body_id), bvh (CMU-style), mixamo, daz (Daz/Poser), xsens (Xsens MVN), \
             optitrack (OptiTrack Motive), vrm (Unity/VRM humanoid), custom (skeleton.joint_map), \
             auto (the preset whose frames are on /tf or in the file)"),
        row("skeleton.smoothing", false, Any,
            "One-euro filter on the joints (Casiez 2012) against pose-estimator jitter: cut-off \
             skeleton.smoothing_min_cutoff + skeleton.smoothing_beta * speed"),
        row("skeleton.smoothing_min_cutoff", 1.0, Floats(0.01, 100.0),
            "Cut-off of a still joint for skeleton.smoothing [Hz]"),
        row("skeleton.smoothing_beta", 0.5, Floats(0.0, 100.0),
            "Cut-off increase per unit joint speed for skeleton.smoothing [Hz per m/s]"),
        row("skeleton.joint_map", Vec::<String>::new(), Any,
            "For skeleton.preset = custom: one `joint:frame` entry per joint (canonical joint \
             names, e.g. pelvis:hip, left_knee:lShin); the essential joints (pelvis, hips, knees, \
             ankles) are required"),
        row("skeleton.body_id", "", Any,
            "ROS4HRI body id that suffixes every frame (l_hip_<id>); used by preset ros4hri"),
        row("skeleton.topic", "skeleton", StartUpOnly,
            "Topic of cloth_sim/msg/Skeleton for skeleton.source = topic"),
        row("skeleton.min_confidence", dec(filter.min_confidence), Floats(0.0, 1.0),
            "Joints with a lower confidence are held at their last good value"),
        row("skeleton.max_coordinate", dec(filter.max_coordinate_m), Floats(1.0, 1e6),
            "A joint coordinate larger than this in magnitude is absurd and held [m]"),
        row("skeleton.max_joint_speed", dec(filter.max_joint_speed_mps), Floats(1.0, 1000.0),
            "A joint moving faster than this since its last good value is held [m/s]"),
        row("skeleton.teleport_distance", dec(filter.teleport_distance_m), Floats(0.05, 100.0),
            "The body moving more than this at once (and faster than skeleton.teleport_speed) is a \
             teleport [m]"),
        row("skeleton.teleport_speed", dec(filter.teleport_speed_mps), Floats(0.1, 1000.0),
            "Speed above which a jump of skeleton.teleport_distance is a teleport [m/s]"),
        row("skeleton.teleport_confirm_samples", filter.teleport_confirm_samples as i64,
            Ints(1, 100),
            "Consecutive samples that confirm a teleport (the cloth is then put on the new place); \
             fewer are rejected"),
        row("skeleton.loop_backward", filter.loop_backward_s, Floats(0.001, 1e6),
            "A stamp this much earlier than the last is a loop (bag restarting): reset [s]"),
        row("skeleton.max_gap", filter.max_gap_s, Floats(0.01, 1e6),
            "A forward gap in the stamps longer than this resets the cloth onto the body [s]"),
        row("skeleton.max_hold", filter.max_hold_s, Floats(0.0, 60.0),
            "An invalid joint is held at its last good value at most this long [s]"),
        row("skeleton.log_interval", filter.log_interval_s, Floats(0.0, 3600.0),
            "Shortest interval between two input-rejection log lines [s]"),
        // Demo dancer.
        row("demo.publish_tf", true, Any,
            "Publish the demo dancer's joint frames on /tf under skeleton.fixed_frame"),
        row("demo.height", demo.height_m, Floats(1.0, 2.2), "Dancer's standing height [m]"),
        row("demo.tempo_bpm", demo.tempo_bpm, Floats(40.0, 160.0), "Dance tempo [beats/min]"),
        row("demo.crouch", demo.crouch_m, Floats(0.0, 0.15),
            "Pelvis lowered by the bent-knee stance [m]"),
        row("demo.step", demo.step_m, Floats(0.0, 0.35), "Length of a kaholo side step [m]"),
        row("demo.sway", demo.sway_m, Floats(0.0, 0.08), "Extra hip sway in kaholo [m]"),
        row("demo.ami_radius", demo.ami_radius_m, Floats(0.0, 0.1),
            "Radius of the 'ami hip circle [m]"),
        row("demo.uwehe_heel", demo.uwehe_heel_deg, Floats(0.0, 50.0), "Heel lift in 'uwehe [deg]"),
        row("demo.intro_beats", demo.intro_beats, Floats(0.0, 32.0),
            "Beats blending the rest pose into the dance [beats]"),
        row("demo.origin_x", demo.origin_xy_m[0], Floats(-1e4, 1e4),
            "Where the dancer stands, x in skeleton.fixed_frame [m]"),
        row("demo.origin_y", demo.origin_xy_m[1], Floats(-1e4, 1e4),
            "Where the dancer stands, y in skeleton.fixed_frame [m]"),
        row("demo.yaw", demo.yaw_rad, Floats(-100.0, 100.0),
            "Which way the dancer faces, about +z from +x [rad]"),
        // Time.
        row("use_sim_time", false, Any,
            "Take 'now' (demo clock, settling when input stops) from /clock \
             (rosgraph_msgs/msg/Clock) instead of the system clock"),

    ]
}

/// A store of [`specs`] with [`validate`] installed.
pub fn store() -> Result<ParameterStore, ParameterError> {
    Ok(ParameterStore::new(specs())?.with_validator(validate))
}

/// The store's validator: the proposed values as a whole must make a [`NodeConfig`], and a
/// fixed `sim.dt` being set (or an integrator being chosen for it) must be one the integrator
/// can carry on this garment and material. A later change of stiffness, mass or garment that
/// makes the fixed substep unstable is accepted; the driver warns and diagnostics say so.
pub fn validate(values: &ParameterValues, changed: &[&str]) -> Result<(), String> {
    let config = node_config(values)?;
    if changed.iter().any(|c| *c == "sim.dt" || *c == "integrator") {
        check_fixed_dt(&config.driver)?;
    }
    Ok(())
}

/// A fixed `sim.dt` the integrator cannot carry on this garment and material is refused, with
/// the bound in the reason.
pub fn check_fixed_dt(config: &DriverConfig) -> Result<(), String> {
    crate::sim::stability::check_fixed_dt(&config.garment, &config.sim).map_err(|e| e.to_string())
}

fn f64_of(v: &ParameterValues, name: &str) -> Result<f64, String> {
    v.f64(name)
        .ok_or_else(|| format!("parameter '{name}' is missing or not a double"))
}

fn f32_of(v: &ParameterValues, name: &str) -> Result<Real, String> {
    f64_of(v, name).map(|x| x as Real)
}

fn i64_of(v: &ParameterValues, name: &str) -> Result<i64, String> {
    v.i64(name)
        .ok_or_else(|| format!("parameter '{name}' is missing or not an integer"))
}

fn str_of<'a>(v: &'a ParameterValues, name: &str) -> Result<&'a str, String> {
    v.str(name)
        .ok_or_else(|| format!("parameter '{name}' is missing or not a string"))
}

fn bool_of(v: &ParameterValues, name: &str) -> Result<bool, String> {
    v.bool(name)
        .ok_or_else(|| format!("parameter '{name}' is missing or not a bool"))
}

fn count_of(v: &ParameterValues, name: &str) -> Result<usize, String> {
    let n = i64_of(v, name)?;
    usize::try_from(n).map_err(|_| format!("parameter '{name}' = {n} must not be negative"))
}

/// The parameter whose [`FilterParams`] field is `field`.
fn filter_param(field: &str) -> &'static str {
    FILTER_NAMES
        .iter()
        .find(|(_, f)| *f == field)
        .map_or("skeleton.filter", |(p, _)| p)
}

/// Values of `garment.type`.
pub const GARMENT_TYPES: [&str; 3] = ["skirt", "pau", "ti_leaf"];

/// The garment of the values.
pub fn garment_of(v: &ParameterValues) -> Result<GarmentSpec, String> {
    let tube = TubeGeometry {
        waist_radius: f32_of(v, "garment.waist_radius")?,
        hem_radius: f32_of(v, "garment.hem_radius")?,
        length: f32_of(v, "garment.length")?,
        waist_height: f32_of(v, "garment.waist_height")?,
    };
    let skirt = crate::sim::SkirtSpec {
        columns: count_of(v, "garment.columns")?,
        rows: count_of(v, "garment.rows")?,
        tube,
    };
    let flare = (tube.hem_radius - tube.waist_radius).abs();
    if flare.is_nan() || flare >= tube.length {
        return Err(format!(
            "garment.hem_radius = {} with garment.waist_radius = {} and garment.length = {}: \
             the flare |hem_radius - waist_radius| = {flare} must be shorter than the length",
            tube.hem_radius, tube.waist_radius, tube.length
        ));
    }
    let kind = str_of(v, "garment.type")?;
    let spec = match kind {
        "skirt" => GarmentSpec::Skirt(skirt),
        "pau" => GarmentSpec::Pau(PauSpec {
            columns: skirt.columns,
            rows: skirt.rows,
            tube,
            fullness: f32_of(v, "garment.fullness")?,
            layers: count_of(v, "garment.layers")?,
            layer_spacing: f32_of(v, "garment.layer_spacing")?,
        }),
        "ti_leaf" => GarmentSpec::TiLeaf(TiLeafSpec {
            strips: count_of(v, "garment.strips")?,
            strip_width: f32_of(v, "garment.strip_width")?,
            rows: skirt.rows,
            tube,
        }),
        other => {
            return Err(format!(
                "garment.type = {other:?} is not allowed: one of {}",
                GARMENT_TYPES.join(", ")
            ))
        }
    };
    Cloth::build(&spec).map_err(|e| {
        let e = e.to_string();
        ["skirt ", "pau ", "ti_leaf "]
            .iter()
            .fold(e, |e, p| e.replace(p, "garment."))
    })?;
    Ok(spec)
}

/// Where the mesh's colours come from (`garment.texture`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TextureChoice {
    /// One colour.
    None,
    /// The built-in hula print.
    Hula,
    /// A PNG file.
    File(String),
}

impl TextureChoice {
    /// The choice of the values (the empty default resolved by the garment type).
    pub fn of(v: &ParameterValues) -> Result<TextureChoice, String> {
        Ok(match str_of(v, "garment.texture")? {
            "" if str_of(v, "garment.type")? == "pau" => TextureChoice::Hula,
            "" | "none" => TextureChoice::None,
            "hula" => TextureChoice::Hula,
            path => TextureChoice::File(path.to_string()),
        })
    }

    /// The image (None for one colour); a file is read and decoded now.
    pub fn load(&self) -> Result<Option<Texture>, TextureError> {
        Ok(match self {
            TextureChoice::None => None,
            TextureChoice::Hula => Some(Texture::hula_print(512, 128)),
            TextureChoice::File(p) => Some(Texture::load(std::path::Path::new(p))?),
        })
    }
}

/// The texture choice of the values; a file must exist and decode (a damaged one is refused
/// with the decoder's reason).
fn texture_choice(v: &ParameterValues) -> Result<TextureChoice, String> {
    let choice = TextureChoice::of(v)?;
    if let TextureChoice::File(_) = &choice {
        choice.load().map_err(|e| e.to_string())?;
    }
    Ok(choice)
}

fn body_of(v: &ParameterValues) -> Result<BodyModel, String> {
    let path = str_of(v, "body.file")?;
    if path.is_empty() {
        return Ok(BodyModel::default_adult());
    }
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("body.file = {path:?}: cannot read it: {e}"))?;
    BodyModel::from_json(&text).map_err(|e| format!("body.file = {path:?}: {e}"))
}

fn naming_error(e: NamingError) -> String {
    match &e {
        NamingError::UnknownPreset { .. } => format!("skeleton.preset: {e}"),
        NamingError::MissingBodyId => format!("skeleton.body_id: {e}"),
        NamingError::BadJointMap { .. } | NamingError::MissingEssential { .. } => e.to_string(),
        NamingError::InvalidPart { part, .. } => {
            let name = match *part {
                "prefix" => "skeleton.frame_prefix",
                "suffix" => "skeleton.frame_suffix",
                _ => "skeleton.body_id",
            };
            format!("{name}: {e}")
        }
        #[allow(unreachable_patterns)]
        _ => format!("skeleton naming: {e}"),
    }
}

fn check_frame(name: &str, value: &str) -> Result<(), String> {
    if value.is_empty() || value.starts_with('/') || value.chars().any(char::is_whitespace) {
        return Err(format!(
            "{name} = {value:?} is not allowed: a tf2 frame name, not empty, without \
             whitespace or a leading '/'"
        ));
    }
    Ok(())
}

/// The simulation parameters of the values, checked by the engine.
fn sim_params_of(v: &ParameterValues) -> Result<SimParams, String> {
    let integrator_name = str_of(v, "integrator")?;
    let integrator = Integrator::from_name(integrator_name).ok_or_else(|| {
        let names: Vec<&str> = Integrator::ALL.iter().map(|i| i.name()).collect();
        format!(
            "integrator = {integrator_name:?} is not allowed: one of {}",
            names.join(", ")
        )
    })?;
    let gravity = v
        .f64_array("sim.gravity")
        .ok_or("parameter 'sim.gravity' is missing or not a double array")?;
    let gravity: [Real; 3] = match gravity {
        [x, y, z] => [*x as Real, *y as Real, *z as Real],
        other => {
            return Err(format!(
                "sim.gravity has {} components; it needs exactly three (x, y, z) [m/s^2]",
                other.len()
            ))
        }
    };
    let sim = SimParams {
        integrator,
        dt: f32_of(v, "sim.dt")?,
        safety: f32_of(v, "sim.safety")?,
        max_substeps: count_of(v, "sim.max_substeps")?,
        gravity,
        cloth: ClothParams {
            stretch_stiffness: f32_of(v, "cloth.stretch_stiffness")?,
            shear_stiffness: f32_of(v, "cloth.shear_stiffness")?,
            bend_stiffness: f32_of(v, "cloth.bend_stiffness")?,
            mass: f32_of(v, "cloth.mass")?,
            damping: f32_of(v, "cloth.damping")?,
            air_drag: f32_of(v, "cloth.air_drag")?,
            self_collision: {
                let name = str_of(v, "cloth.self_collision")?;
                SelfCollision::from_name(name).ok_or_else(|| {
                    format!("cloth.self_collision = {name:?} is not allowed: one of auto, on, off")
                })?
            },
            self_distance: f32_of(v, "cloth.self_distance")?,
        },
        collision: CollisionParams {
            stiffness: f32_of(v, "collision.stiffness")?,
            damping: f32_of(v, "collision.damping")?,
            friction: f32_of(v, "collision.friction")?,
            thickness: f32_of(v, "collision.thickness")?,
            radius_scale: f32_of(v, "body.radius_scale")?,
            projection: bool_of(v, "collision.projection")?,
        },
        wind: WindParams {
            strength: f32_of(v, "wind.strength")?,
            direction: f32_of(v, "wind.direction")?,
            frequency: f32_of(v, "wind.frequency")?,
            phase: f32_of(v, "wind.phase")?,
        },
        cull_capsules: bool_of(v, "sim.cull_capsules")?,
        broad_phase: bool_of(v, "sim.broad_phase")?,
        threads: count_of(v, "sim.threads")?,
    };
    // The engine's check names the parameter and its range in our names.
    sim.validate().map_err(|e| e.to_string())?;
    Ok(sim)
}

/// The input filter's thresholds of the values, checked by the filter.
fn filter_of(v: &ParameterValues) -> Result<FilterParams, String> {
    let confirm = i64_of(v, "skeleton.teleport_confirm_samples")?;
    let filter = FilterParams {
        min_confidence: f32_of(v, "skeleton.min_confidence")?,
        max_coordinate_m: f32_of(v, "skeleton.max_coordinate")?,
        max_joint_speed_mps: f32_of(v, "skeleton.max_joint_speed")?,
        teleport_distance_m: f32_of(v, "skeleton.teleport_distance")?,
        teleport_speed_mps: f32_of(v, "skeleton.teleport_speed")?,
        teleport_confirm_samples: u32::try_from(confirm).unwrap_or(0),
        loop_backward_s: f64_of(v, "skeleton.loop_backward")?,
        max_gap_s: f64_of(v, "skeleton.max_gap")?,
        max_hold_s: f64_of(v, "skeleton.max_hold")?,
        log_interval_s: f64_of(v, "skeleton.log_interval")?,
    };
    filter.validate().map_err(|e| {
        format!(
            "{} = {} is out of range: [{}, {}]",
            filter_param(e.name),
            e.value,
            e.min,
            e.max
        )
    })?;
    Ok(filter)
}

/// The engine and input settings of a full set of values, checked as the driver checks them.
pub fn driver_config(v: &ParameterValues) -> Result<DriverConfig, String> {
    let sim = sim_params_of(v)?;
    let filter = filter_of(v)?;
    let config = DriverConfig {
        sim,
        garment: garment_of(v)?,
        body: body_of(v)?,
        rate_hz: f64_of(v, "sim.rate_hz")?,
        filter,
        layer_pass: false,
        smoothing: if bool_of(v, "skeleton.smoothing")? {
            Some(crate::skeleton::smoothing::OneEuroParams {
                min_cutoff: f64_of(v, "skeleton.smoothing_min_cutoff")?,
                beta: f64_of(v, "skeleton.smoothing_beta")?,
                d_cutoff: 1.0,
            })
        } else {
            None
        },
        fit: match str_of(v, "body.fit")? {
            "auto" => true,
            "off" => false,
            other => {
                return Err(format!(
                    "body.fit = {other:?} is not allowed: auto (radii and waist follow the \
                     performer's legs) or off"
                ))
            }
        },
    };
    // Whatever is left (the rate, anything the driver adds later) in the driver's words.
    Driver::new(config.clone()).map_err(|e| e.to_string())?;
    Ok(config)
}

/// The demo dancer of the values, checked by [`HulaDancer::new`].
pub fn demo_config(v: &ParameterValues) -> Result<DemoConfig, String> {
    let dancer = HulaDancerParams {
        height_m: f64_of(v, "demo.height")?,
        tempo_bpm: f64_of(v, "demo.tempo_bpm")?,
        crouch_m: f64_of(v, "demo.crouch")?,
        step_m: f64_of(v, "demo.step")?,
        sway_m: f64_of(v, "demo.sway")?,
        ami_radius_m: f64_of(v, "demo.ami_radius")?,
        uwehe_heel_deg: f64_of(v, "demo.uwehe_heel")?,
        intro_beats: f64_of(v, "demo.intro_beats")?,
        origin_xy_m: [f64_of(v, "demo.origin_x")?, f64_of(v, "demo.origin_y")?],
        yaw_rad: f64_of(v, "demo.yaw")?,
    };
    HulaDancer::new(dancer.clone()).map_err(|e| {
        let crate::skeleton::demo::DemoError::OutOfRange {
            name,
            value,
            min,
            max,
        } = &e;
        let param = DEMO_NAMES
            .iter()
            .find(|(_, f)| f == name)
            .map_or("demo", |(p, _)| p);
        format!("{param} = {value} is out of range: [{min}, {max}]")
    })?;
    Ok(DemoConfig {
        dancer,
        publish_tf: bool_of(v, "demo.publish_tf")?,
    })
}

/// Everything the executables take from a full set of values; the error names the parameter
/// and what is allowed.
pub fn node_config(v: &ParameterValues) -> Result<NodeConfig, String> {
    let source_name = str_of(v, "skeleton.source")?;
    let source = SkeletonSource::from_name(source_name).ok_or_else(|| {
        format!("skeleton.source = {source_name:?} is not allowed: one of demo, tf, topic, bvh")
    })?;
    let fixed_frame = str_of(v, "skeleton.fixed_frame")?.to_string();
    check_frame("skeleton.fixed_frame", &fixed_frame)?;
    let prefix = str_of(v, "skeleton.frame_prefix")?;
    let suffix = str_of(v, "skeleton.frame_suffix")?;
    let preset = str_of(v, "skeleton.preset")?;
    let joint_map = v
        .str_array("skeleton.joint_map")
        .ok_or("parameter 'skeleton.joint_map' is missing or not a string array")?;
    let naming = if Preset::from_name(preset) == Ok(Preset::Custom) {
        FrameNaming::custom(prefix, suffix, joint_map)
    } else {
        FrameNaming::from_params(preset, prefix, suffix, str_of(v, "skeleton.body_id")?)
    }
    .map_err(naming_error)?;
    let topic = str_of(v, "skeleton.topic")?.to_string();
    if topic.is_empty() {
        return Err("skeleton.topic must not be empty".into());
    }
    let bvh_file = str_of(v, "skeleton.bvh_file")?.to_string();
    let units = str_of(v, "skeleton.bvh_units")?;
    let up = str_of(v, "skeleton.bvh_up")?;
    let bvh = BvhOptions {
        units: Units::from_name(units).ok_or_else(|| {
            format!("skeleton.bvh_units = {units:?} is not allowed: one of auto, m, cm, inch, cmu")
        })?,
        up: UpAxis::from_name(up)
            .ok_or_else(|| format!("skeleton.bvh_up = {up:?} is not allowed: y or z"))?,
        ..Default::default()
    };
    if source == SkeletonSource::Bvh {
        if bvh_file.is_empty() {
            return Err("skeleton.source = bvh needs skeleton.bvh_file".into());
        }
        // The file is read here so that a damaged one is refused with its line, not run.
        crate::app::clip::ClipSource::open(std::path::Path::new(&bvh_file), bvh, &naming)
            .map_err(|e| format!("skeleton.bvh_file: {e}"))?;
    }
    Ok(NodeConfig {
        driver: driver_config(v)?,
        skeleton: SkeletonConfig {
            source,
            fixed_frame,
            naming,
            frame_prefix: prefix.to_string(),
            frame_suffix: suffix.to_string(),
            topic,
            bvh_file,
            bvh,
        },
        demo: demo_config(v)?,
        use_sim_time: bool_of(v, "use_sim_time")?,
        texture: texture_choice(v)?,
    })
}

/// The `cloth.*` values of material `name` for the garment of `values`: stretch, shear and
/// bend stiffness (real-time capped) and the mass of the garment's area. Empty for
/// [`CUSTOM_MATERIAL`].
pub fn material_values(
    values: &ParameterValues,
    name: &str,
) -> Result<Vec<(String, ParameterValue)>, String> {
    if name == CUSTOM_MATERIAL {
        return Ok(Vec::new());
    }
    let material = Material::by_name(name).ok_or_else(|| {
        let mut names = vec![CUSTOM_MATERIAL];
        names.extend(Material::names());
        format!(
            "cloth.material = {name:?} is not allowed: one of {}",
            names.join(", ")
        )
    })?;
    let area = Cloth::build(&garment_of(values)?)
        .map_err(|e| e.to_string())?
        .total_area();
    let p = ClothParams::from_material(material, area);
    Ok([
        ("cloth.stretch_stiffness", p.stretch_stiffness),
        ("cloth.shear_stiffness", p.shear_stiffness),
        ("cloth.bend_stiffness", p.bend_stiffness),
        ("cloth.mass", p.mass),
    ]
    .into_iter()
    .map(|(n, x)| (n.to_string(), ParameterValue::Double(dec(x))))
    .collect())
}

/// The parameters a process of the node starts with (`cloth_node`, `cloth_replay`, the
/// benches).
pub struct Startup {
    /// The declared parameters, with the files' and `-p` values applied.
    pub store: ParameterStore,
    /// What they configure.
    pub config: NodeConfig,
    /// Names the files or `-p` gave that the node does not declare (ignored; to warn about).
    pub undeclared: Vec<String>,
}

/// Why the start-up parameters were refused.
#[derive(Debug, thiserror::Error)]
pub enum StartupError {
    /// A parameter file could not be read or parsed.
    #[error(transparent)]
    File(#[from] crate::ros::param_file::ParamFileError),
    /// A value was refused.
    #[error(transparent)]
    Parameter(#[from] ParameterError),
    /// The values do not make a configuration.
    #[error("{0}")]
    Config(String),
}

/// The parameters as the node starts: the declared defaults, then the parameter files and
/// `-p` of `ros` that apply to the node `node` in code, `fqn` fully qualified.
pub fn startup(
    ros: &crate::ros::args::RosArgs,
    node: &str,
    fqn: &str,
) -> Result<Startup, StartupError> {
    let overrides = crate::ros::param_file::collect_overrides(ros, node, fqn)?;
    let mut store = store()?;
    let undeclared = apply_startup(&mut store, overrides.into_iter().collect())?;
    let config = node_config(store.values()).map_err(StartupError::Config)?;
    Ok(Startup {
        store,
        config,
        undeclared,
    })
}

/// Applies start-up values (`-p`, parameter files) to `store`, then the material preset if
/// one was chosen, without overriding a `cloth.*` value given explicitly. Returns the
/// undeclared names (to warn about). On error nothing is changed.
pub fn apply_startup(
    store: &mut ParameterStore,
    overrides: Vec<(String, ParameterValue)>,
) -> Result<Vec<String>, ParameterError> {
    let explicit: HashSet<String> = overrides.iter().map(|(n, _)| n.clone()).collect();
    let before = store.values().clone();
    let unknown = store.apply_overrides(overrides.clone())?;
    let material = store
        .values()
        .str("cloth.material")
        .unwrap_or(CUSTOM_MATERIAL)
        .to_string();
    let preset = material_values(store.values(), &material)
        .map_err(|reason| ParameterError::Rejected { reason })?;
    let preset: Vec<_> = preset
        .into_iter()
        .filter(|(n, _)| !explicit.contains(n))
        .collect();
    if !preset.is_empty() {
        if let Err(e) = store.apply_overrides(preset) {
            // Put the state back as it was before this call.
            let restore: Vec<_> = before
                .iter()
                .map(|(n, v)| (n.to_string(), v.clone()))
                .collect();
            let _ = store.apply_overrides(restore);
            return Err(e);
        }
    }
    Ok(unknown)
}

/// The parameter table as Markdown (name, type, default, range or choices, description), for
/// README: `cloth_node --print-parameters`. Generated from [`specs`], so it cannot drift.
pub fn markdown_table() -> String {
    use crate::ros::dds::parameters::NumericRange;
    let mut s = String::from(
        "| parameter | type | default | range | description |\n|---|---|---|---|---|\n",
    );
    for p in specs() {
        let range = match &p.range {
            Some(NumericRange::Float(r)) => format!("[{}, {}]", r.from, r.to),
            Some(NumericRange::Integer(r)) => format!("[{}, {}]", r.from, r.to),
            None if !p.choices.is_empty() => p.choices.join(", "),
            None => String::new(),
        };
        let ro = if p.read_only { " (start-up only)" } else { "" };
        s.push_str(&format!(
            "| `{}` | {} | `{}` | {} | {}{} |\n",
            p.name,
            p.default.type_name(),
            p.default,
            range,
            p.description.replace('|', "/"),
            ro
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `startup` applies `-p` as the node does, names the undeclared and refuses a bad value
    /// with its name.
    #[test]
    fn startup_applies_the_values_names_the_undeclared_and_refuses_bad_ones() {
        use crate::ros::args::RosArgs;
        let args = |a: &[&str]| RosArgs::parse(a.iter().copied()).unwrap().0;
        let ok = args(&["--ros-args", "-p", "garment.rows:=30", "-p", "no.such:=1"]);
        let s = startup(&ok, "cloth_sim", "/cloth_sim").unwrap();
        assert_eq!(s.undeclared, ["no.such"]);
        assert_eq!(s.store.values().i64("garment.rows"), Some(30));
        match &s.config.driver.garment {
            GarmentSpec::Skirt(k) => assert_eq!(k.rows, 30),
            g => panic!("{g:?}"),
        }
        let bad = args(&["--ros-args", "-p", "garment.rows:=-3"]);
        let e = startup(&bad, "cloth_sim", "/cloth_sim")
            .err()
            .expect("refused");
        assert!(e.to_string().contains("garment.rows"), "{e}");
        let missing = args(&["--ros-args", "--params-file", "/nonexistent/p.yaml"]);
        let e = startup(&missing, "cloth_sim", "/cloth_sim")
            .err()
            .expect("refused");
        assert!(matches!(e, StartupError::File(_)), "{e}");
    }

    fn values_with(set: &[(&str, ParameterValue)]) -> Result<ParameterStore, String> {
        let mut s = store().map_err(|e| e.to_string())?;
        for (n, v) in set {
            s.set(n, v.clone())?;
        }
        Ok(s)
    }

    #[test]
    fn defaults_make_the_engine_defaults() {
        let s = store().unwrap();
        let c = node_config(s.values()).unwrap();
        let d = DriverConfig::default();
        assert_eq!(c.driver.sim.integrator, d.sim.integrator);
        assert_eq!(c.driver.garment, d.garment);
        assert_eq!(c.driver.rate_hz, d.rate_hz);
        assert_eq!(c.driver.filter, d.filter);
        assert!((c.driver.sim.cloth.mass - d.sim.cloth.mass).abs() < 1e-6);
        assert!((c.driver.sim.cloth.damping - d.sim.cloth.damping).abs() < 1e-7);
        assert_eq!(c.skeleton.source, SkeletonSource::Demo);
        assert_eq!(c.skeleton.fixed_frame, "world");
        assert_eq!(c.demo.dancer, HulaDancerParams::default());
        // Shortest decimals, as `ros2 param get` shows them.
        assert_eq!(s.values().f64("cloth.damping"), Some(0.05));
    }

    #[test]
    fn interface_names_are_declared() {
        let names: Vec<String> = specs().into_iter().map(|s| s.name).collect();
        for n in INTERFACE_PARAMETERS {
            assert!(names.iter().any(|x| x == n), "{n} not declared");
        }
        for spec in specs() {
            assert!(!spec.description.is_empty(), "{} undocumented", spec.name);
        }
    }

    #[test]
    fn values_map_to_the_config() {
        let s = values_with(&[
            ("integrator", "rk4".into()),
            ("cloth.mass", 0.5.into()),
            ("collision.friction", 0.8.into()),
            ("garment.columns", 32i64.into()),
            ("skeleton.min_confidence", 0.6.into()),
            ("demo.tempo_bpm", 100.0.into()),
            ("skeleton.source", "topic".into()),
        ])
        .unwrap();
        let c = node_config(s.values()).unwrap();
        assert_eq!(c.driver.sim.integrator, Integrator::Rk4);
        assert_eq!(c.driver.sim.cloth.mass, 0.5);
        assert_eq!(c.driver.sim.collision.friction, 0.8);
        let GarmentSpec::Skirt(skirt) = &c.driver.garment else {
            panic!("a skirt")
        };
        assert_eq!(skirt.columns, 32);
        assert_eq!(c.driver.filter.min_confidence, 0.6);
        assert_eq!(c.demo.dancer.tempo_bpm, 100.0);
        assert_eq!(c.skeleton.source, SkeletonSource::Topic);
    }

    #[test]
    fn a_fixed_dt_over_the_bound_is_refused_and_a_later_stiffening_warns() {
        let mut s = store().unwrap();
        // The default skirt's FB Euler bound is 146 µs.
        let e = s.set("sim.dt", 0.001.into()).unwrap_err();
        assert!(e.contains("fb_euler's stability bound 1.4"), "{e}");
        assert_eq!(
            s.values().f64("sim.dt"),
            Some(0.0),
            "a refused set changes nothing"
        );
        s.set("sim.dt", 1e-4.into()).unwrap();
        // RK4's bound is longer (2.785 instead of 2), explicit Euler runs at FB Euler's.
        s.set("sim.dt", 1.8e-4.into()).unwrap_err();
        s.set_all(vec![
            ("integrator".into(), "rk4".into()),
            ("sim.dt".into(), 1.8e-4.into()),
        ])
        .unwrap();
        // The implicit schemes carry any substep; leaving them with that substep is refused.
        s.set_all(vec![
            ("integrator".into(), "fast_implicit".into()),
            ("sim.dt".into(), 0.02.into()),
        ])
        .unwrap();
        s.set("integrator", "implicit_euler".into()).unwrap();
        let e = s.set("integrator", "fb_euler".into()).unwrap_err();
        assert!(e.contains("sim.dt = 0.02"), "{e}");
        s.set_all(vec![
            ("integrator".into(), "fb_euler".into()),
            ("sim.dt".into(), 1e-4.into()),
        ])
        .unwrap();
        let d = Driver::new(node_config(s.values()).unwrap().driver).unwrap();
        assert_eq!(d.fixed_dt_problem(), None);
        // Four times stiffer halves the bound: accepted (not a sim.dt change), but reported.
        s.set("cloth.stretch_stiffness", 8000.0.into()).unwrap();
        let d = Driver::new(node_config(s.values()).unwrap().driver).unwrap();
        let p = d
            .fixed_dt_problem()
            .expect("the driver reports the unstable substep");
        assert!(
            p.contains("sim.dt = 0.0001") && p.contains("stability bound"),
            "{p}"
        );
    }

    #[test]
    fn a_refused_set_names_the_parameter_and_changes_nothing() {
        let mut s = store().unwrap();
        let before = s.values().clone();
        let e = s.set("collision.friction", 5.0.into()).unwrap_err();
        assert!(
            e.contains("collision.friction") && e.contains("[0, 2]"),
            "{e}"
        );
        // In the spec's range but refused by the engine (mass must be positive).
        let e = s.set("cloth.mass", 0.0.into()).unwrap_err();
        assert!(e.contains("cloth.mass") && e.contains("(0, 100]"), "{e}");
        // Cross-parameter: a flare longer than the skirt.
        let e = s.set("garment.hem_radius", 1.5.into()).unwrap_err();
        assert!(
            e.contains("garment.hem_radius") && e.contains("length"),
            "{e}"
        );
        let e = s.set("integrator", "verlet".into()).unwrap_err();
        assert!(e.contains("integrator") && e.contains("fb_euler"), "{e}");
        let e = s.set("skeleton.preset", "ros4hri".into()).unwrap_err();
        assert!(e.contains("skeleton.body_id"), "{e}");
        let e = s.set("skeleton.fixed_frame", "/world".into()).unwrap_err();
        assert!(e.contains("skeleton.fixed_frame"), "{e}");
        let e = s
            .set("body.file", "/nonexistent/body.json".into())
            .unwrap_err();
        assert!(e.contains("body.file"), "{e}");
        let e = s.set("sim.gravity", vec![0.0, 1.0].into()).unwrap_err();
        assert!(e.contains("sim.gravity"), "{e}");
        assert_eq!(s.values(), &before);
    }

    #[test]
    fn material_preset_writes_cloth_values_but_explicit_ones_win() {
        let mut s = store().unwrap();
        let unknown = apply_startup(
            &mut s,
            vec![
                ("cloth.material".into(), "heavy_wool".into()),
                ("cloth.bend_stiffness".into(), 7.0.into()),
                ("no.such".into(), 1.0.into()),
            ],
        )
        .unwrap();
        assert_eq!(unknown, vec!["no.such".to_string()]);
        let wool = material_values(s.values(), "heavy_wool").unwrap();
        let mass = wool.iter().find(|(n, _)| n == "cloth.mass").unwrap();
        assert_eq!(s.get("cloth.mass"), Some(&mass.1));
        assert_eq!(s.values().f64("cloth.bend_stiffness"), Some(7.0));
        // Wool is heavier than the cotton default.
        let cotton = material_values(s.values(), "cotton").unwrap();
        let cotton_mass = cotton.iter().find(|(n, _)| n == "cloth.mass").unwrap();
        assert!(mass.1.as_f64().unwrap() > cotton_mass.1.as_f64().unwrap());
        assert!(material_values(s.values(), "custom").unwrap().is_empty());
        assert!(material_values(s.values(), "denim").is_err());
    }

    #[test]
    fn a_refused_startup_changes_nothing() {
        let mut s = store().unwrap();
        let before = s.values().clone();
        let r = apply_startup(&mut s, vec![("cloth.mass".into(), (-1.0).into())]);
        assert!(r.is_err());
        assert_eq!(s.values(), &before);
    }
}
