//! The ROS messages of a frame: the particle cloud, the mesh and body markers, diagnostics.
//!
//! Buffers are kept between frames, so a stream of same-sized frames allocates nothing new
//! for the cloud and the mesh. Bytes: the cloud is 28 B a particle (x y z, penetration, speed,
//! u, v as float32); the mesh marker is 24 B a vertex (geometry_msgs/Point is 3 × float64) with
//! one colour for the whole mesh, or, when the garment has a print, 16 B more a vertex for its
//! colour there (sampled once per garment: a particle's texture coordinates never change).

use crate::app::driver::{Driver, FrameEvent};
use crate::app::texture::Texture;
use crate::ros::msgs::builtin_interfaces::Time;
use crate::ros::msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use crate::ros::msgs::geometry_msgs::{Point, Pose, Quaternion, Vector3};
use crate::ros::msgs::sensor_msgs::PointCloud2;
use crate::ros::msgs::std_msgs::{ColorRGBA, Header};
use crate::ros::msgs::visualization_msgs::{Marker, MarkerArray};
use crate::sim::contact::Capsule;
use crate::sim::Simulation;

/// Colour of the cloth mesh (a hula pāʻū red).
pub const CLOTH_COLOR: ColorRGBA = ColorRGBA {
    r: 0.86,
    g: 0.18,
    b: 0.24,
    a: 1.0,
};
/// Colour of body capsules that can reach the garment.
pub const BODY_COLOR: ColorRGBA = ColorRGBA {
    r: 0.87,
    g: 0.72,
    b: 0.6,
    a: 0.6,
};
/// Colour of capsules culled for this frame.
pub const CULLED_COLOR: ColorRGBA = ColorRGBA {
    r: 0.6,
    g: 0.6,
    b: 0.65,
    a: 0.25,
};

/// Builds the frame's messages, reusing its buffers.
pub struct OutputBuilder {
    frame_id: String,
    cloud: PointCloud2,
    markers: MarkerArray,
    speed: Vec<f32>,
    u: Vec<f32>,
    v: Vec<f32>,
    texture: Option<Texture>,
    /// The print's colour at each particle (empty: one colour, or not sampled yet).
    particle_colors: Vec<ColorRGBA>,
}

/// What a frame's cloud and markers show: the garment's fixed data and the frame's state, as
/// slices of a [`Simulation`] ([`FrameView::of`]) or of a copy taken at the frame (the replay
/// encodes on a thread of its own).
#[derive(Clone, Copy)]
pub struct FrameView<'a> {
    /// Texture coordinates per particle.
    pub uv: &'a [[f32; 2]],
    /// The mesh's triangles (particle indices).
    pub triangles: &'a [[u32; 3]],
    /// Positions x, y, z per particle.
    pub pos: [&'a [f32]; 3],
    /// Velocities x, y, z per particle.
    pub vel: [&'a [f32]; 3],
    /// Penetration depth per particle, m.
    pub penetration: &'a [f32],
    /// The body's capsules.
    pub capsules: &'a [Capsule],
    /// Per capsule: it can reach the garment this frame (missing: yes).
    pub active: &'a [bool],
}

impl<'a> FrameView<'a> {
    /// The frame `sim` is at.
    pub fn of(sim: &'a Simulation) -> Self {
        let s = sim.state();
        let cloth = sim.cloth();
        FrameView {
            uv: &cloth.uv,
            triangles: &cloth.triangles,
            pos: [&s.x, &s.y, &s.z],
            vel: [&s.vx, &s.vy, &s.vz],
            penetration: sim.penetration(),
            capsules: sim.capsules(),
            active: sim.active_capsules(),
        }
    }
}

/// A stamp from simulated seconds.
pub fn stamp(time: f64) -> Time {
    Time::from_secs_f64(time.max(0.0))
}

impl OutputBuilder {
    /// Messages in frame `frame_id` (`skeleton.fixed_frame`).
    pub fn new(frame_id: impl Into<String>) -> Self {
        OutputBuilder {
            frame_id: frame_id.into(),
            cloud: PointCloud2::default(),
            markers: MarkerArray::default(),
            speed: Vec::new(),
            u: Vec::new(),
            v: Vec::new(),
            texture: None,
            particle_colors: Vec::new(),
        }
    }

    /// The print the mesh shows (`None`: one colour); sampled at the next markers.
    pub fn set_texture(&mut self, texture: Option<Texture>) {
        self.texture = texture;
        self.particle_colors.clear();
    }

    /// The print's colour at each particle of `frame` (empty without a print).
    pub fn particle_colors(&mut self, frame: FrameView<'_>) -> &[ColorRGBA] {
        let uv = frame.uv;
        if let Some(t) = &self.texture {
            if self.particle_colors.len() != uv.len() {
                self.particle_colors.clear();
                self.particle_colors.extend(uv.iter().map(|&[u, v]| {
                    let [r, g, b, a] = t.sample(u, v);
                    ColorRGBA { r, g, b, a }
                }));
            }
        }
        &self.particle_colors
    }

    /// Change the output frame.
    pub fn set_frame_id(&mut self, frame_id: &str) {
        self.frame_id = frame_id.to_string();
    }

    fn header(&self, time: f64) -> Header {
        Header {
            stamp: stamp(time),
            frame_id: self.frame_id.clone(),
        }
    }

    /// `cloth/points`: one point per particle, float32 `x y z penetration speed u v`.
    pub fn cloud(&mut self, frame: FrameView<'_>, time: f64) -> &PointCloud2 {
        let uv = frame.uv;
        self.u.clear();
        self.u.extend(uv.iter().map(|t| t[0]));
        self.v.clear();
        self.v.extend(uv.iter().map(|t| t[1]));
        let [vx, vy, vz] = frame.vel;
        self.speed.clear();
        self.speed.extend(
            vx.iter()
                .zip(vy)
                .zip(vz)
                .map(|((x, y), z)| (x * x + y * y + z * z).sqrt()),
        );
        let [x, y, z] = frame.pos;
        let header = self.header(time);
        self.cloud
            .fill_f32_columns(
                header,
                &[
                    ("x", x),
                    ("y", y),
                    ("z", z),
                    ("penetration", frame.penetration),
                    ("speed", &self.speed),
                    ("u", &self.u),
                    ("v", &self.v),
                ],
            )
            .expect("columns have one length and distinct names");
        &self.cloud
    }

    /// `cloth/markers`: a DELETEALL first when the topology changed, then the `cloth`
    /// TRIANGLE_LIST mesh and the `body` capsules (a cylinder and two end spheres each).
    pub fn markers(&mut self, frame: FrameView<'_>, event: &FrameEvent) -> &MarkerArray {
        if event.topology_changed {
            // A new garment: its particles and texture coordinates are new.
            self.particle_colors.clear();
        }
        self.particle_colors(frame);
        let header = self.header(event.time);
        let mut k = 0;
        let mut next = |markers: &mut Vec<Marker>| -> usize {
            if markers.len() <= k {
                markers.push(Marker::default());
            }
            k += 1;
            k - 1
        };
        let m = &mut self.markers.markers;
        if event.topology_changed {
            let i = next(m);
            m[i] = Marker {
                header: header.clone(),
                action: Marker::DELETEALL,
                ..Default::default()
            };
        }
        // The mesh.
        let i = next(m);
        fill_mesh(&mut m[i], &header, frame, &self.particle_colors);
        // The body.
        for (c, cap) in frame.capsules.iter().enumerate() {
            let color = if frame.active.get(c).copied().unwrap_or(true) {
                BODY_COLOR
            } else {
                CULLED_COLOR
            };
            let base = 3 * c as i32;
            let i = next(m);
            m[i] = cylinder(&header, base, cap, color);
            let i = next(m);
            m[i] = sphere(&header, base + 1, cap.a, cap.ra, color);
            let i = next(m);
            m[i] = sphere(&header, base + 2, cap.b, cap.rb, color);
        }
        m.truncate(k);
        &self.markers
    }

    /// `/diagnostics`: one status with the step's figures and the input counters.
    /// `step_seconds` (wall time of the frame) is left out when `None`, so that a replay's
    /// output does not depend on the machine.
    pub fn diagnostics(
        &self,
        name: &str,
        driver: &Driver,
        event: &FrameEvent,
        step_seconds: Option<f64>,
        extra: &[(&str, String)],
    ) -> DiagnosticArray {
        let header = self.header(event.time);
        let mut values = Vec::new();
        let mut level = DiagnosticStatus::OK;
        let mut message = String::from("simulating");
        if let Some(s) = step_seconds {
            values.push(KeyValue::new("step_time_ms", format!("{:.3}", s * 1e3)));
        }
        let r = &event.report;
        values.push(KeyValue::new("substeps", r.substeps));
        values.push(KeyValue::new("dt_s", format!("{:.3e}", r.dt)));
        values.push(KeyValue::new(
            "integrator",
            driver.config().sim.integrator.name(),
        ));
        if let Some(sim) = driver.sim() {
            if let Some(warning) = sim_values(&mut values, driver, sim, r) {
                level = DiagnosticStatus::WARN;
                message = warning;
            }
        } else {
            level = DiagnosticStatus::WARN;
            message = "waiting for a usable skeleton".into();
        }
        let ds = driver.stats();
        values.push(KeyValue::new("samples", ds.samples));
        values.push(KeyValue::new("samples_rejected", ds.rejected));
        values.push(KeyValue::new("frames_held", ds.held_frames));
        for (k, v) in driver.filter().stats().fields() {
            values.push(KeyValue::new(format!("input_{k}"), v));
        }
        for (k, v) in extra {
            values.push(KeyValue::new(*k, v));
        }
        if driver.paused() {
            message = "paused".into();
        }
        DiagnosticArray {
            header,
            status: vec![DiagnosticStatus {
                level,
                name: name.to_string(),
                message,
                hardware_id: "cloth_sim".into(),
                values,
            }],
        }
    }
}

/// The simulation's figures of a frame into `values`; a warning for the status message when
/// the state was rolled back or a fixed substep is unstable.
fn sim_values(
    values: &mut Vec<KeyValue>,
    driver: &Driver,
    sim: &Simulation,
    r: &crate::sim::world::FrameReport,
) -> Option<String> {
    let st = sim.stats();
    let e = sim.energy();
    values.push(KeyValue::new("particles", sim.particle_count()));
    values.push(KeyValue::new("springs", sim.cloth().springs.count()));
    values.push(KeyValue::new("capsules", r.capsules_total));
    values.push(KeyValue::new("capsules_active", r.capsules_active));
    values.push(KeyValue::new("pair_tests", r.pairs_tested));
    values.push(KeyValue::new("pairs_culled", r.pairs_culled));
    values.push(KeyValue::new(
        "max_penetration_m",
        format!("{:.5}", r.max_penetration),
    ));
    let pen = driver.penetration().summary();
    values.push(KeyValue::new(
        "penetration_p50_m",
        format!("{:.5}", pen.p50_m),
    ));
    values.push(KeyValue::new(
        "penetration_p99_m",
        format!("{:.5}", pen.p99_m),
    ));
    values.push(KeyValue::new(
        "penetration_max_m",
        format!("{:.5}", pen.max_m),
    ));
    values.push(KeyValue::new(
        "particle_frames_over_5mm",
        pen.particle_frames_over_5mm,
    ));
    values.push(KeyValue::new("projected", r.projected));
    values.push(KeyValue::new("pinched", r.pinched));
    values.push(KeyValue::new(
        "body_fit_scale",
        format!("{:.3}", driver.fit_scale()),
    ));
    values.push(KeyValue::new("energy_j", format!("{:.6}", e.total())));
    values.push(KeyValue::new(
        "kinetic_energy_j",
        format!("{:.6}", e.kinetic),
    ));
    values.push(KeyValue::new("non_finite_events", st.non_finite_events));
    values.push(KeyValue::new("resets", st.resets));
    values.push(KeyValue::new(
        "stability_dt_s",
        format!(
            "{:.3e}",
            sim.stability().dt_for(driver.config().sim.integrator)
        ),
    ));
    let mut warning = None;
    if st.non_finite_events > 0 {
        warning = Some(format!(
            "{} non-finite states rolled back",
            st.non_finite_events
        ));
    }
    if let Some(p) = driver.fixed_dt_problem() {
        values.push(KeyValue::new("fixed_dt_unstable", "true"));
        warning = Some(p.to_string());
    }
    if driver.config().sim.integrator == crate::sim::Integrator::FastImplicit {
        let fs = sim.solver_stats();
        values.push(KeyValue::new("solver_iterations", fs.iterations));
        values.push(KeyValue::new("solver_factorizations", fs.factorizations));
        values.push(KeyValue::new("solver_fallbacks", fs.fallbacks));
    }
    warning
}

/// Fills `mk` with the `cloth` TRIANGLE_LIST mesh of `frame`, per-vertex `colors` where there
/// are any (buffers reused).
fn fill_mesh(mk: &mut Marker, header: &Header, frame: FrameView<'_>, colors: &[ColorRGBA]) {
    mk.header = header.clone();
    mk.ns = "cloth".into();
    mk.id = 0;
    mk.type_ = Marker::TRIANGLE_LIST;
    mk.action = Marker::ADD;
    mk.pose = Pose {
        position: Point::default(),
        orientation: Quaternion::default(),
    };
    mk.scale = Vector3 {
        x: 1.0,
        y: 1.0,
        z: 1.0,
    };
    mk.color = CLOTH_COLOR;
    mk.frame_locked = false;
    mk.colors.clear();
    let [x, y, z] = frame.pos;
    mk.points.clear();
    for t in frame.triangles {
        for &v in t {
            let v = v as usize;
            mk.points.push(Point {
                x: x[v] as f64,
                y: y[v] as f64,
                z: z[v] as f64,
            });
            if let Some(c) = colors.get(v) {
                mk.colors.push(*c);
            }
        }
    }
}

/// Quaternion turning +z onto unit `d`.
fn z_to(d: [f64; 3]) -> Quaternion {
    // Half-way vector method; opposite of +z turns about x.
    let (x, y, z) = (d[0], d[1], d[2]);
    if z < -0.999_999 {
        return Quaternion {
            x: 1.0,
            y: 0.0,
            z: 0.0,
            w: 0.0,
        };
    }
    let (qx, qy, qz, qw) = (-y, x, 0.0, 1.0 + z);
    let n = (qx * qx + qy * qy + qz * qz + qw * qw).sqrt();
    Quaternion {
        x: qx / n,
        y: qy / n,
        z: qz / n,
        w: qw / n,
    }
}

fn cylinder(header: &Header, id: i32, c: &Capsule, color: ColorRGBA) -> Marker {
    let a = [c.a[0] as f64, c.a[1] as f64, c.a[2] as f64];
    let b = [c.b[0] as f64, c.b[1] as f64, c.b[2] as f64];
    let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let dir = if len > 1e-9 {
        [d[0] / len, d[1] / len, d[2] / len]
    } else {
        [0.0, 0.0, 1.0]
    };
    let r = 0.5 * (c.ra + c.rb) as f64;
    Marker {
        header: header.clone(),
        ns: "body".into(),
        id,
        type_: Marker::CYLINDER,
        action: Marker::ADD,
        pose: Pose {
            position: Point {
                x: 0.5 * (a[0] + b[0]),
                y: 0.5 * (a[1] + b[1]),
                z: 0.5 * (a[2] + b[2]),
            },
            orientation: z_to(dir),
        },
        scale: Vector3 {
            x: 2.0 * r,
            y: 2.0 * r,
            z: len.max(1e-6),
        },
        color,
        ..Default::default()
    }
}

fn sphere(header: &Header, id: i32, p: [f32; 3], r: f32, color: ColorRGBA) -> Marker {
    let d = 2.0 * r as f64;
    Marker {
        header: header.clone(),
        ns: "body".into(),
        id,
        type_: Marker::SPHERE,
        action: Marker::ADD,
        pose: Pose {
            position: Point {
                x: p[0] as f64,
                y: p[1] as f64,
                z: p[2] as f64,
            },
            orientation: Quaternion::default(),
        },
        scale: Vector3 { x: d, y: d, z: d },
        color,
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::app::driver::{Driver, DriverConfig};
    use crate::skeleton::demo::HulaDancer;
    use crate::skeleton::filter::RawSample;

    #[test]
    fn messages_of_a_frame_have_the_interface_layout() {
        let mut d = Driver::new(DriverConfig::default()).unwrap();
        let dancer = HulaDancer::default();
        let mut events = vec![];
        for k in 0..10 {
            d.push(
                &RawSample::from_pose(&dancer.pose_at(k as f64 / 60.0)),
                &mut |e, _| events.push(*e),
            );
        }
        let sim = d.sim().unwrap();
        let mut out = OutputBuilder::new("world");
        let cloud = out.cloud(FrameView::of(sim), events[1].time).clone();
        assert_eq!(cloud.width as usize, sim.particle_count());
        assert_eq!(
            cloud
                .fields
                .iter()
                .map(|f| f.name.as_str())
                .collect::<Vec<_>>()[..3],
            ["x", "y", "z"]
        );
        assert_eq!(cloud.header.frame_id, "world");
        let first = out.markers(FrameView::of(sim), &events[0]).clone();
        assert_eq!(first.markers[0].action, Marker::DELETEALL);
        let mesh = &first.markers[1];
        assert_eq!(
            (mesh.ns.as_str(), mesh.type_),
            ("cloth", Marker::TRIANGLE_LIST)
        );
        assert_eq!(mesh.points.len(), 3 * sim.cloth().triangles.len());
        assert!(mesh.color.a > 0.0 && mesh.pose.orientation.w == 1.0 && mesh.scale.x == 1.0);
        let later = out.markers(FrameView::of(sim), &events[2]);
        assert!(later.markers.iter().all(|m| m.action == Marker::ADD));
        assert_eq!(
            later.markers.iter().filter(|m| m.ns == "body").count(),
            3 * sim.capsules().len()
        );
        let diag = out.diagnostics("cloth_sim", &d, &events[2], None, &[]);
        assert!(diag.status[0]
            .values
            .iter()
            .any(|kv| kv.key == "max_penetration_m"));
    }

    #[test]
    fn a_print_colours_each_vertex_at_its_uv_and_the_cloud_carries_u_v() {
        use crate::sim::{GarmentSpec, PauSpec};
        let cfg = DriverConfig {
            garment: GarmentSpec::Pau(PauSpec {
                columns: 16,
                rows: 5,
                ..Default::default()
            }),
            // 16 columns are too coarse for self-collision between the layers (refused).
            sim: crate::sim::SimParams {
                cloth: crate::sim::ClothParams {
                    self_collision: crate::sim::self_contact::SelfCollision::Off,
                    ..Default::default()
                },
                ..Default::default()
            },
            ..Default::default()
        };
        let mut d = Driver::new(cfg).unwrap();
        let dancer = HulaDancer::default();
        let mut events = vec![];
        for k in 0..3 {
            d.push(
                &RawSample::from_pose(&dancer.pose_at(k as f64 / 60.0)),
                &mut |e, _| events.push(*e),
            );
        }
        let sim = d.sim().unwrap();
        // 2 × 1 texels: red for u < 0.5, blue for u ≥ 0.5 (nearest at the texel centres).
        let tex = Texture::from_texels(2, 1, vec![[1.0, 0.0, 0.0, 1.0], [0.0, 0.0, 1.0, 1.0]]);
        let mut out = OutputBuilder::new("world");
        out.set_texture(tex);
        let mk = out.markers(FrameView::of(sim), &events[0]).markers[1].clone();
        let tris = &sim.cloth().triangles;
        assert_eq!(mk.colors.len(), mk.points.len());
        for (k, c) in mk.colors.iter().enumerate() {
            let [u, _] = sim.cloth().uv[tris[k / 3][k % 3] as usize];
            // Linear between the centres u = 0.25 (red) and 0.75 (blue), periodic.
            let w = ((u - 0.25).rem_euclid(1.0) * 2.0).min(2.0 - (u - 0.25).rem_euclid(1.0) * 2.0);
            assert!(
                (c.b - w).abs() < 1e-5 && (c.r - (1.0 - w)).abs() < 1e-5,
                "u {u}: {c:?}"
            );
        }
        // Column 4 of 16 is u = 0.25: pure red.
        let p = 4 * 5 + 2;
        assert_eq!(
            out.particle_colors(FrameView::of(sim))[p],
            ColorRGBA {
                r: 1.0,
                g: 0.0,
                b: 0.0,
                a: 1.0
            }
        );
        let cloud = out.cloud(FrameView::of(sim), events[1].time).clone();
        let names: Vec<_> = cloud.fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["x", "y", "z", "penetration", "speed", "u", "v"]);
        assert_eq!(cloud.point_step, 28);
        let field = |name: &str, i: usize| {
            let f = cloud.fields.iter().find(|f| f.name == name).unwrap();
            let at = i * cloud.point_step as usize + f.offset as usize;
            f32::from_le_bytes(cloud.data[at..at + 4].try_into().unwrap())
        };
        assert_eq!((field("u", p), field("v", p)), (0.25, 0.5));
        // Without a print: one colour, no per-vertex colours.
        out.set_texture(None);
        assert!(out.markers(FrameView::of(sim), &events[1]).markers[0]
            .colors
            .is_empty());
    }

    #[test]
    fn z_to_maps_z_onto_the_direction() {
        for d in [
            [1.0, 0.0, 0.0],
            [0.0, 0.6, 0.8],
            [0.0, 0.0, -1.0],
            [0.0, 0.0, 1.0],
        ] {
            let q = z_to(d);
            // Rotate +z by q: third column of the rotation matrix.
            let (x, y, z, w) = (q.x, q.y, q.z, q.w);
            let col = [
                2.0 * (x * z + w * y),
                2.0 * (y * z - w * x),
                1.0 - 2.0 * (x * x + y * y),
            ];
            for k in 0..3 {
                assert!((col[k] - d[k]).abs() < 1e-9, "{d:?} -> {col:?}");
            }
        }
    }
}
