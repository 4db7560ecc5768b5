//! The run log: one MCAP file per run (every attempt, re-plans included) laid out as a
//! rosbag2 recording, so `ros2 bag`, rosbags and Foxglove read it whole. Every channel is
//! `cdr` with a `ros2msg` schema (the MCAP ros2 profile) and carries the
//! `offered_qos_profiles` metadata rosbag2 writes.
//!
//! | topic | type | QoS |
//! | --- | --- | --- |
//! | `/robot_description` | `std_msgs/msg/String` (the URDF) | reliable, transient local |
//! | `/tf_static` | `tf2_msgs/msg/TFMessage` (`world` → root, fixed joints) | reliable, transient local |
//! | `/tf` | `tf2_msgs/msg/TFMessage` (moving joints, cubes under `world`), 20 Hz | reliable, volatile |
//! | `/joint_states` | `sensor_msgs/msg/JointState`, 100 Hz | reliable, volatile |
//! | `/clock` | `rosgraph_msgs/msg/Clock`, 100 Hz | reliable, volatile |
//! | `/cogent/gripper` | `cogent_msgs/msg/GripperState`, 100 Hz | reliable, volatile |
//! | `/cogent/gripper_command` | `cogent_msgs/msg/GripperCommand` | reliable, volatile |
//! | `/cogent/plan` | `cogent_msgs/msg/PlanEvent` | reliable, volatile |
//! | `/cogent/scene` | `visualization_msgs/msg/MarkerArray`, 1 Hz | reliable, volatile |
//! | `/camera/NAME/image/compressed` | `sensor_msgs/msg/CompressedImage` (PNG), 5 Hz ([`LogOptions`]) | reliable, volatile |
//! | `/camera/NAME/camera_info` | `sensor_msgs/msg/CameraInfo`, with each image | reliable, volatile |
//!
//! One pair of camera topics per camera of the scene (`overview`, `hand` in the bundled
//! scenes). Frames are rendered only while recording, at [`CAMERA_HZ`] of sim time by default
//! (at the first `/tf` sample due, so at most 50 ms late), and once more when the run ends.
//! Each camera has `camera_NAME_link` (x forward, z up) and under it
//! `camera_NAME_optical` (x right, y down, z forward: the images' `frame_id`), both in
//! `/tf_static`: a world camera under `world`, the hand camera under `panda_hand`.
//!
//! Time: the epoch is the wall clock when the recording starts; every stamp, log time and
//! publish time is that epoch plus the sim time elapsed since then (what a `use_sim_time`
//! node sees on `/clock`). The epoch is also kept in the file's `cogent` metadata record.
//!
//! A [`RunRecorder`] is opened once per run (by [`super::run::run_task`]'s caller, through
//! `RunConfig::recorder`) and handed to each attempt's execution; the task runner adds a
//! `replan` event between attempts and closes it with [`RunRecorder::finish`], which writes
//! the run's outcome (`completed` or `failed`) as the last plan event.

use super::camera::{png_bytes, CameraSpec, Mount};
use super::robot::JointState;
use super::ros2::markers::{marker_array, world_shapes};
use super::ros2::msgs::{
    decode_cdr, encode_cdr, schema, CameraInfoMsg, ClockMsg, CompressedImageMsg, GripperCommandMsg,
    GripperStateMsg, HeaderMsg, JointStateMsg, PlanEventMsg, RegionOfInterestMsg, StringMsg,
    TfMessageMsg, TimeMsg, TransformMsg, TransformStampedMsg,
};
use super::ros2::robot_model::{FrameTransform, RobotModel};
use super::scene::PANDA_URDF;
use super::world::SimWorld;
use super::{Outcome, SimError, SimReport};
use crate::validate::PlanStep;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::{BufWriter, Cursor, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// rosbag2's `offered_qos_profiles` for a reliable publisher, volatile or transient local
/// (the Humble form: integer policies, "infinite" durations).
pub fn offered_qos_profiles(transient_local: bool) -> String {
    const INF: &str = "    sec: 9223372036\n    nsec: 854775807";
    format!(
        "- history: 3\n  depth: 0\n  reliability: 1\n  durability: {}\n  deadline:\n{INF}\n  lifespan:\n{INF}\n  liveliness: 1\n  liveliness_lease_duration:\n{INF}\n  avoid_ros_namespace_conventions: false",
        if transient_local { 1 } else { 2 }
    )
}

/// A channel of the log: topic, ROS type, and whether it is latched (transient local).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Topic {
    pub name: &'static str,
    pub ros_type: &'static str,
    pub transient_local: bool,
}

/// Every channel the log writes, in registration order.
pub const TOPICS: &[Topic] = &[
    Topic { name: "/robot_description", ros_type: "std_msgs/msg/String", transient_local: true },
    Topic { name: "/tf_static", ros_type: "tf2_msgs/msg/TFMessage", transient_local: true },
    Topic { name: "/tf", ros_type: "tf2_msgs/msg/TFMessage", transient_local: false },
    Topic { name: "/joint_states", ros_type: "sensor_msgs/msg/JointState", transient_local: false },
    Topic { name: "/clock", ros_type: "rosgraph_msgs/msg/Clock", transient_local: false },
    Topic {
        name: "/cogent/gripper",
        ros_type: "cogent_msgs/msg/GripperState",
        transient_local: false,
    },
    Topic {
        name: "/cogent/gripper_command",
        ros_type: "cogent_msgs/msg/GripperCommand",
        transient_local: false,
    },
    Topic { name: "/cogent/plan", ros_type: "cogent_msgs/msg/PlanEvent", transient_local: false },
    Topic {
        name: "/cogent/scene",
        ros_type: "visualization_msgs/msg/MarkerArray",
        transient_local: false,
    },
];

/// The image topic of camera `name`.
pub fn camera_image_topic(name: &str) -> String {
    format!("/camera/{name}/image/compressed")
}

/// The camera-info topic of camera `name`.
pub fn camera_info_topic(name: &str) -> String {
    format!("/camera/{name}/camera_info")
}

/// The optical frame of camera `name` (the images' `frame_id`).
pub fn camera_optical_frame(name: &str) -> String {
    format!("camera_{name}_optical")
}

/// The body frame of camera `name` (x forward, y left, z up).
pub fn camera_link_frame(name: &str) -> String {
    format!("camera_{name}_link")
}

/// A channel of one recording: the fixed [`TOPICS`] and two per camera of the scene.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Channel {
    pub name: String,
    pub ros_type: &'static str,
    pub transient_local: bool,
}

/// Every channel a recording of `cameras` writes, in registration order.
pub fn channels(cameras: &[CameraSpec]) -> Vec<Channel> {
    let mut out: Vec<Channel> = TOPICS
        .iter()
        .map(|t| Channel {
            name: t.name.to_string(),
            ros_type: t.ros_type,
            transient_local: t.transient_local,
        })
        .collect();
    for c in cameras {
        out.push(Channel {
            name: camera_image_topic(&c.name),
            ros_type: "sensor_msgs/msg/CompressedImage",
            transient_local: false,
        });
        out.push(Channel {
            name: camera_info_topic(&c.name),
            ros_type: "sensor_msgs/msg/CameraInfo",
            transient_local: false,
        });
    }
    out
}

/// The pose of the optical frame in the camera's body frame (REP 103: optical z is body x,
/// optical x is body −y, optical y is body −z).
fn optical_in_link() -> nalgebra::Isometry3<f64> {
    use nalgebra::{Matrix3, Rotation3, UnitQuaternion};
    let m = Matrix3::new(0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 0.0, -1.0, 0.0);
    nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::identity(),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m)),
    )
}

/// The static frames of a camera: mount → `camera_NAME_link` → `camera_NAME_optical`.
pub fn camera_frames(spec: &CameraSpec) -> Result<Vec<FrameTransform>, SimError> {
    let optical = spec.pose_in_mount()?;
    let parent = match spec.mount {
        Mount::World => super::ros2::robot_model::WORLD_FRAME.to_string(),
        Mount::Hand => "panda_hand".to_string(),
    };
    Ok(vec![
        FrameTransform {
            parent,
            child: camera_link_frame(&spec.name),
            transform: optical * optical_in_link().inverse(),
        },
        FrameTransform {
            parent: camera_link_frame(&spec.name),
            child: camera_optical_frame(&spec.name),
            transform: optical_in_link(),
        },
    ])
}

/// `sensor_msgs/CameraInfo` of a camera: no distortion (`plumb_bob` with zeros), K from the
/// intrinsics, R identity, P = [K | 0].
pub fn camera_info(spec: &CameraSpec, header: HeaderMsg) -> CameraInfoMsg {
    let (fx, fy, cx, cy) = (spec.fx, spec.fy, spec.cx, spec.cy);
    CameraInfoMsg {
        header,
        height: spec.height,
        width: spec.width,
        distortion_model: "plumb_bob".into(),
        d: vec![0.0; 5],
        k: [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        binning_x: 0,
        binning_y: 0,
        roi: RegionOfInterestMsg::default(),
    }
}

/// A plan event, as the executor reports it and the reader hands it back.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlanEvent {
    /// `attempt`, `start`, `end`, `mismatch`, `attempt-end`, `replan` or `outcome`.
    pub event: String,
    pub step: usize,
    pub action: String,
    pub args: Vec<String>,
    /// Sim time (s) since the recording started.
    pub sim_time: f64,
    #[serde(default)]
    pub facts: Vec<String>,
    #[serde(default)]
    pub missing: Vec<String>,
    #[serde(default)]
    pub unexpected: Vec<String>,
    #[serde(default)]
    pub notes: Vec<String>,
    /// Which attempt of the run (0 = the first plan, then one per re-plan).
    #[serde(default)]
    pub attempt: u32,
    /// On `attempt-end`: the attempt's outcome kind; on `outcome`: `completed` or `failed`.
    #[serde(default)]
    pub outcome: String,
}

/// Where the log goes.
enum Target {
    /// A file, written under a temporary name beside it and renamed when finished.
    File { path: PathBuf },
    /// A rosbag2 directory: `metadata.yaml` and `<dir name>_0.mcap`.
    Bag { dir: PathBuf, file: PathBuf },
    /// Kept in memory (handed back by `finish`).
    Memory,
}

enum Sink {
    File(BufWriter<tempfile::NamedTempFile>),
    Memory(Cursor<Vec<u8>>),
}

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self {
            Sink::File(f) => f.write(buf),
            Sink::Memory(m) => m.write(buf),
        }
    }
    fn flush(&mut self) -> std::io::Result<()> {
        match self {
            Sink::File(f) => f.flush(),
            Sink::Memory(m) => m.flush(),
        }
    }
}

impl Seek for Sink {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        match self {
            Sink::File(f) => f.seek(pos),
            Sink::Memory(m) => m.seek(pos),
        }
    }
}

/// Per-channel message counts and the time span, for `metadata.yaml` and reports.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecordingStats {
    /// Topic → message count.
    pub counts: BTreeMap<String, u64>,
    /// First and last log time (ns since the Unix epoch).
    pub start_ns: u64,
    pub end_ns: u64,
    /// Camera frames rendered for the log (every camera counted) and the wall time they took
    /// (rendering and PNG encoding, ms).
    pub camera_frames: u64,
    pub camera_ms: f64,
}

/// A finished recording.
#[derive(Debug)]
pub struct Recording {
    /// The `.mcap` file (inside the bag directory for a bag), or `None` in memory.
    pub path: Option<PathBuf>,
    /// The bag directory, for a bag.
    pub bag: Option<PathBuf>,
    /// The file's bytes, for an in-memory recording.
    pub bytes: Option<Vec<u8>>,
    pub stats: RecordingStats,
    /// The run's outcome as written: `completed` or `failed`.
    pub outcome: String,
}

struct Inner {
    writer: Option<mcap::Writer<Sink>>,
    target: Target,
    channels: BTreeMap<String, u16>,
    /// Every channel, in registration order (for `metadata.yaml`).
    channel_list: Vec<Channel>,
    cameras: Vec<CameraSpec>,
    /// Camera period (s of sim time).
    camera_period: f64,
    next_camera: f64,
    model: RobotModel,
    seq: u32,
    /// Wall clock at the start (ns since the Unix epoch).
    epoch_ns: u64,
    /// Sim time at the start (s).
    sim_origin: f64,
    attempt: u32,
    attempts_begun: u32,
    /// Last commanded finger opening (m).
    command_width: f64,
    next_scene: f64,
    last_ns: u64,
    stats: RecordingStats,
    finished: Option<String>,
}

/// The run log writer: opened once per run, shared by every attempt (a cheap clone of one
/// handle), closed once by [`RunRecorder::finish`].
#[derive(Clone)]
pub struct RunRecorder {
    inner: Arc<Mutex<Inner>>,
}

impl std::fmt::Debug for RunRecorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("RunRecorder")
    }
}

/// Period of `/cogent/scene` (s of sim time).
const SCENE_PERIOD: f64 = 1.0;

/// Default rate of the camera topics (per s of sim time).
pub const CAMERA_HZ: f64 = 5.0;

/// What a recording carries beyond the fixed [`TOPICS`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LogOptions {
    /// Camera frames per second of sim time, every camera of the scene (0: no camera topics).
    pub camera_hz: f64,
}

impl Default for LogOptions {
    fn default() -> Self {
        LogOptions { camera_hz: CAMERA_HZ }
    }
}

impl LogOptions {
    /// A recording without camera topics (nothing rendered).
    pub fn without_cameras() -> Self {
        LogOptions { camera_hz: 0.0 }
    }

    /// Checks the rate: finite, 0 or between 0.1 and 100 Hz.
    pub fn check(&self) -> Result<(), SimError> {
        let hz = self.camera_hz;
        if hz == 0.0 || (hz.is_finite() && (0.1..=100.0).contains(&hz)) {
            Ok(())
        } else {
            Err(SimError::Data {
                what: "camera rate".into(),
                message: format!("{hz} Hz is not 0 (off) or between 0.1 and 100"),
            })
        }
    }
}

fn io_err(path: &Path, reason: std::io::Error) -> SimError {
    SimError::Io { path: path.to_path_buf(), reason }
}

/// A temporary file beside the target, readable like any file the user writes.
fn partial_file() -> tempfile::Builder<'static, 'static> {
    let mut b = tempfile::Builder::new();
    b.prefix(".cogent-").suffix(".mcap.partial");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(std::fs::Permissions::from_mode(0o644));
    }
    b
}

fn poisoned() -> SimError {
    SimError::Mcap("the run log was poisoned by a panic in another thread".into())
}

impl RunRecorder {
    /// Opens `path` (written as a temporary file beside it, renamed by `finish`), with the
    /// camera topics at [`CAMERA_HZ`].
    pub fn create(path: &Path, world: &SimWorld) -> Result<RunRecorder, SimError> {
        Self::create_with(path, world, LogOptions::default())
    }

    /// [`RunRecorder::create`] with options.
    pub fn create_with(
        path: &Path,
        world: &SimWorld,
        opts: LogOptions,
    ) -> Result<RunRecorder, SimError> {
        opts.check()?;
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let tmp = partial_file().tempfile_in(&dir).map_err(|e| io_err(&dir, e))?;
        Self::open(
            Sink::File(BufWriter::new(tmp)),
            Target::File { path: path.to_path_buf() },
            world,
            opts,
        )
    }

    /// Creates the rosbag2 directory `dir` (which must not exist, as with `ros2 bag record
    /// -o`) holding `<name>_0.mcap`; `finish` adds `metadata.yaml`.
    pub fn create_bag(dir: &Path, world: &SimWorld) -> Result<RunRecorder, SimError> {
        Self::create_bag_with(dir, world, LogOptions::default())
    }

    /// [`RunRecorder::create_bag`] with options.
    pub fn create_bag_with(
        dir: &Path,
        world: &SimWorld,
        opts: LogOptions,
    ) -> Result<RunRecorder, SimError> {
        opts.check()?;
        if dir.exists() {
            return Err(SimError::Data {
                what: format!("bag directory {}", dir.display()),
                message: "already exists (a bag is written into a new directory)".into(),
            });
        }
        std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
        let name = dir.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
        let file = dir.join(format!("{}_0.mcap", if name.is_empty() { "cogent" } else { &name }));
        let tmp = partial_file().tempfile_in(dir).map_err(|e| io_err(dir, e))?;
        Self::open(
            Sink::File(BufWriter::new(tmp)),
            Target::Bag { dir: dir.to_path_buf(), file },
            world,
            opts,
        )
    }

    /// A recording kept in memory.
    pub fn in_memory(world: &SimWorld) -> Result<RunRecorder, SimError> {
        Self::in_memory_with(world, LogOptions::default())
    }

    /// [`RunRecorder::in_memory`] with options.
    pub fn in_memory_with(world: &SimWorld, opts: LogOptions) -> Result<RunRecorder, SimError> {
        opts.check()?;
        Self::open(Sink::Memory(Cursor::new(Vec::new())), Target::Memory, world, opts)
    }

    fn open(
        sink: Sink,
        target: Target,
        world: &SimWorld,
        opts: LogOptions,
    ) -> Result<RunRecorder, SimError> {
        let model = RobotModel::from_urdf(PANDA_URDF)?;
        let mut writer =
            mcap::WriteOptions::new().profile("ros2").library("cogent").create(sink)?;
        let mut schemas: BTreeMap<&str, u16> = BTreeMap::new();
        let mut channels = BTreeMap::new();
        let cameras = if opts.camera_hz > 0.0 { world.scene.cameras() } else { Vec::new() };
        let channel_list = self::channels(&cameras);
        for t in &channel_list {
            let sid = match schemas.get(t.ros_type) {
                Some(id) => *id,
                None => {
                    let text = schema(t.ros_type).ok_or_else(|| {
                        SimError::Mcap(format!("no ros2msg definition of {}", t.ros_type))
                    })?;
                    let id = writer.add_schema(t.ros_type, "ros2msg", text.as_bytes())?;
                    schemas.insert(t.ros_type, id);
                    id
                }
            };
            let meta = BTreeMap::from([(
                "offered_qos_profiles".to_string(),
                offered_qos_profiles(t.transient_local),
            )]);
            channels.insert(t.name.clone(), writer.add_channel(sid, &t.name, "cdr", &meta)?);
        }
        let epoch_ns = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0);
        writer.write_metadata(&mcap::records::Metadata {
            name: "cogent".into(),
            metadata: BTreeMap::from([
                ("epoch_ns".to_string(), epoch_ns.to_string()),
                ("time".to_string(), "stamps are epoch_ns plus sim time".to_string()),
                ("scene".to_string(), world.scene.name.clone()),
            ]),
        })?;
        let rec = RunRecorder {
            inner: Arc::new(Mutex::new(Inner {
                writer: Some(writer),
                target,
                channels,
                channel_list,
                cameras,
                camera_period: if opts.camera_hz > 0.0 { 1.0 / opts.camera_hz } else { 0.0 },
                next_camera: f64::NEG_INFINITY,
                model,
                seq: 0,
                epoch_ns,
                sim_origin: world.time,
                attempt: 0,
                attempts_begun: 0,
                command_width: world.robot.target_q.iter().skip(7).sum(),
                next_scene: f64::NEG_INFINITY,
                last_ns: 0,
                stats: RecordingStats::default(),
                finished: None,
            })),
        };
        {
            let mut g = rec.lock()?;
            let stamp = g.stamp(world.time);
            let urdf = StringMsg { data: g.model.urdf.clone() };
            g.put("/robot_description", stamp, &urdf)?;
            let root_pose = world
                .frames()
                .into_iter()
                .find(|(n, _)| *n == g.model.root)
                .map(|(_, p)| p)
                .unwrap_or_else(nalgebra::Isometry3::identity);
            let mut frames = g.model.static_transforms(&root_pose);
            for c in &g.cameras {
                frames.extend(camera_frames(c)?);
            }
            let st = tf_message(&frames, stamp);
            g.put("/tf_static", stamp, &st)?;
            g.cameras(world)?;
        }
        Ok(rec)
    }

    fn lock(&self) -> Result<std::sync::MutexGuard<'_, Inner>, SimError> {
        self.inner.lock().map_err(|_| poisoned())
    }

    /// Starts an attempt (a plan about to run): a plan event `attempt` listing the steps.
    /// Returns the attempt's number (0 for the first).
    pub fn begin_attempt(&self, world: &SimWorld, steps: &[PlanStep]) -> Result<u32, SimError> {
        let mut g = self.lock()?;
        g.attempt = g.attempts_begun;
        g.attempts_begun += 1;
        let ev = PlanEvent {
            event: "attempt".into(),
            sim_time: world.time,
            facts: steps.iter().map(|s| s.to_string()).collect(),
            ..PlanEvent::default()
        };
        g.plan(&ev, -1)?;
        g.next_scene = f64::NEG_INFINITY;
        g.scene(world)?;
        Ok(g.attempt)
    }

    /// Logs a plan event of the current attempt (`ev.sim_time` is the world's sim time).
    pub fn plan_event(&self, ev: &PlanEvent) -> Result<(), SimError> {
        self.lock()?.plan(ev, ev.step as i32)
    }

    /// Logs a joint state sample: `/joint_states`, `/clock` and `/cogent/gripper`.
    pub fn joint_state(&self, world: &SimWorld, st: &JointState) -> Result<(), SimError> {
        let mut g = self.lock()?;
        let stamp = g.stamp(world.time);
        let js = JointStateMsg {
            header: HeaderMsg { stamp, frame_id: String::new() },
            name: world.joint_names(),
            position: st.position.clone(),
            velocity: st.velocity.clone(),
            effort: st.effort.clone(),
        };
        g.put("/joint_states", stamp, &js)?;
        g.put("/clock", stamp, &ClockMsg { clock: stamp })?;
        let gripper = GripperStateMsg {
            header: HeaderMsg { stamp, frame_id: "panda_hand".into() },
            width: st.position.iter().skip(7).sum(),
            effort: st.effort.iter().skip(7).map(|e| e.abs()).sum(),
            command_width: g.command_width,
            held: world.attached.as_ref().map(|a| a.cube.clone()).unwrap_or_default(),
        };
        g.put("/cogent/gripper", stamp, &gripper)
    }

    /// Logs the frames: `/tf`, and `/cogent/scene` once per second of sim time.
    pub fn tf(&self, world: &SimWorld) -> Result<(), SimError> {
        let mut g = self.lock()?;
        let stamp = g.stamp(world.time);
        let msg = tf_message(&g.model.dynamic_transforms(&world.frames()), stamp);
        g.put("/tf", stamp, &msg)?;
        g.scene(world)?;
        g.cameras(world)
    }

    /// Logs a gripper command: to `width` (m, between the pads) in `duration` (s).
    pub fn gripper_command(
        &self,
        world: &SimWorld,
        width: f64,
        duration: f64,
    ) -> Result<(), SimError> {
        let mut g = self.lock()?;
        g.command_width = width;
        let stamp = g.stamp(world.time);
        let msg = GripperCommandMsg {
            header: HeaderMsg { stamp, frame_id: "panda_hand".into() },
            width,
            duration,
            max_effort: super::robot::FINGER_EFFORT * 2.0,
        };
        g.put("/cogent/gripper_command", stamp, &msg)
    }

    /// Ends an attempt with its report: a plan event `attempt-end` with the outcome kind.
    pub fn end_attempt(&self, world: &SimWorld, report: &SimReport) -> Result<(), SimError> {
        let mut g = self.lock()?;
        let ev = PlanEvent {
            event: "attempt-end".into(),
            sim_time: world.time,
            facts: report.final_facts.clone(),
            missing: report.last_check.missing(),
            outcome: outcome_kind(&report.outcome).into(),
            notes: outcome_notes(report),
            ..PlanEvent::default()
        };
        g.plan(&ev, -1)
    }

    /// Writes the run's outcome (`completed` when `end.completed`, else `failed`) as the last
    /// plan event, the summary, and moves the file into place (for a bag, also
    /// `metadata.yaml`). Only the first call writes; later ones fail.
    pub fn finish(&self, world: &SimWorld, end: &RunEnd) -> Result<Recording, SimError> {
        let mut g = self.lock()?;
        let outcome = if end.completed { "completed" } else { "failed" };
        let ev = PlanEvent {
            event: "outcome".into(),
            sim_time: world.time,
            facts: end.facts.clone(),
            missing: end.missing.clone(),
            outcome: outcome.into(),
            notes: end.notes.clone(),
            ..PlanEvent::default()
        };
        g.plan(&ev, -1)?;
        g.scene(world)?;
        g.next_camera = f64::NEG_INFINITY;
        g.cameras(world)?;
        g.finished = Some(outcome.into());
        let mut writer = g.writer.take().ok_or_else(|| SimError::Mcap("finished twice".into()))?;
        writer.finish()?;
        let sink = writer.into_inner();
        let stats = g.stats.clone();
        let (path, bag, bytes) = match (sink, &g.target) {
            (Sink::Memory(c), _) => (None, None, Some(c.into_inner())),
            (Sink::File(f), Target::File { path }) => {
                persist(f, path)?;
                (Some(path.clone()), None, None)
            }
            (Sink::File(f), Target::Bag { dir, file }) => {
                persist(f, file)?;
                let yaml = bag_metadata(file, &stats, &g.channel_list);
                let meta = dir.join("metadata.yaml");
                std::fs::write(&meta, yaml).map_err(|e| io_err(&meta, e))?;
                (Some(file.clone()), Some(dir.clone()), None)
            }
            (Sink::File(_), Target::Memory) => {
                return Err(SimError::Mcap("a file recording without a path".into()))
            }
        };
        Ok(Recording { path, bag, bytes, stats, outcome: outcome.into() })
    }
}

/// How a run ended, as its last plan event records it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunEnd {
    /// Every step ran and the goal held (`completed`); otherwise the run `failed`.
    pub completed: bool,
    /// The final perceived facts.
    pub facts: Vec<String>,
    /// The facts of the last kernel checked that did not hold.
    pub missing: Vec<String>,
    /// What happened, in words.
    pub notes: Vec<String>,
}

impl RunEnd {
    /// The end of a run that was this one execution.
    pub fn of_attempt(report: &SimReport) -> RunEnd {
        RunEnd {
            completed: report.outcome == Outcome::Completed,
            facts: report.final_facts.clone(),
            missing: report.last_check.missing(),
            notes: outcome_notes(report),
        }
    }
}

fn persist(f: BufWriter<tempfile::NamedTempFile>, path: &Path) -> Result<(), SimError> {
    let tmp = f.into_inner().map_err(|e| io_err(path, e.into_error()))?;
    tmp.as_file().sync_all().map_err(|e| io_err(path, e))?;
    tmp.persist(path).map_err(|e| io_err(path, e.error))?;
    Ok(())
}

/// The kebab-case kind of an outcome (`completed`, `mismatch`, `no-skill`, ...).
pub fn outcome_kind(o: &Outcome) -> &'static str {
    match o {
        Outcome::Completed => "completed",
        Outcome::Mismatch { .. } => "mismatch",
        Outcome::NoSkill { .. } => "no-skill",
        Outcome::SkillFailed { .. } => "skill-failed",
        Outcome::Cancelled { .. } => "cancelled",
    }
}

fn outcome_notes(report: &SimReport) -> Vec<String> {
    vec![match &report.outcome {
        Outcome::Completed => "every kernel held, the goal's included".to_string(),
        Outcome::Mismatch { step, missing } => {
            format!("kernel failed before step {}: missing {}", step + 1, missing.join(" "))
        }
        Outcome::NoSkill { step, action } => format!("step {}: no skill for {action}", step + 1),
        Outcome::SkillFailed { step, action, message } => {
            format!("step {} ({action}) failed: {message}", step + 1)
        }
        Outcome::Cancelled { step } => format!("cancelled during step {}", step + 1),
    }]
}

fn tf_message(transforms: &[FrameTransform], stamp: TimeMsg) -> TfMessageMsg {
    TfMessageMsg {
        transforms: transforms
            .iter()
            .map(|t| TransformStampedMsg {
                header: HeaderMsg { stamp, frame_id: t.parent.clone() },
                child_frame_id: t.child.clone(),
                transform: TransformMsg::from_iso(&t.transform),
            })
            .collect(),
    }
}

impl Inner {
    fn stamp(&self, sim_time: f64) -> TimeMsg {
        let dt = ((sim_time - self.sim_origin).max(0.0) * 1e9).round() as u64;
        TimeMsg::from_nanos(self.epoch_ns + dt)
    }

    fn put<T: Serialize>(&mut self, topic: &str, stamp: TimeMsg, msg: &T) -> Result<(), SimError> {
        let data = encode_cdr(msg)?;
        let channel = *self
            .channels
            .get(topic)
            .ok_or_else(|| SimError::Mcap(format!("no channel {topic}")))?;
        let writer =
            self.writer.as_mut().ok_or_else(|| SimError::Mcap("the log is finished".into()))?;
        self.seq = self.seq.wrapping_add(1);
        // Log times never go back, even if a caller hands in an older sim time.
        let ns = stamp.nanos().max(self.last_ns);
        self.last_ns = ns;
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.seq,
            log_time: ns,
            publish_time: ns,
        };
        writer.write_to_known_channel(&header, &data)?;
        *self.stats.counts.entry(topic.to_string()).or_insert(0) += 1;
        if self.stats.start_ns == 0 {
            self.stats.start_ns = ns;
        }
        self.stats.end_ns = ns;
        Ok(())
    }

    fn plan(&mut self, ev: &PlanEvent, step: i32) -> Result<(), SimError> {
        let stamp = self.stamp(ev.sim_time);
        let msg = PlanEventMsg {
            header: HeaderMsg { stamp, frame_id: String::new() },
            attempt: self.attempt,
            phase: ev.event.clone(),
            step,
            action: ev.action.clone(),
            args: ev.args.clone(),
            facts: ev.facts.clone(),
            missing: ev.missing.clone(),
            unexpected: ev.unexpected.clone(),
            notes: ev.notes.clone(),
            outcome: ev.outcome.clone(),
        };
        self.put("/cogent/plan", stamp, &msg)
    }

    /// Renders every camera when its period is up: a PNG on the image topic and the
    /// camera info, both stamped with the frame's sim time.
    fn cameras(&mut self, world: &SimWorld) -> Result<(), SimError> {
        if world.time < self.next_camera || self.cameras.is_empty() {
            return Ok(());
        }
        self.next_camera = world.time + self.camera_period - 1e-9;
        let stamp = self.stamp(world.time);
        for spec in self.cameras.clone() {
            let t0 = std::time::Instant::now();
            let (frame, _) = super::render::render(world, &spec)?;
            let png = png_bytes(&frame.rgb)?;
            self.stats.camera_ms += t0.elapsed().as_secs_f64() * 1e3;
            self.stats.camera_frames += 1;
            let header = HeaderMsg { stamp, frame_id: camera_optical_frame(&spec.name) };
            let img =
                CompressedImageMsg { header: header.clone(), format: "png".into(), data: png };
            self.put(&camera_image_topic(&spec.name), stamp, &img)?;
            self.put(&camera_info_topic(&spec.name), stamp, &camera_info(&spec, header))?;
        }
        Ok(())
    }

    fn scene(&mut self, world: &SimWorld) -> Result<(), SimError> {
        if world.time < self.next_scene {
            return Ok(());
        }
        self.next_scene = world.time + SCENE_PERIOD;
        let stamp = self.stamp(world.time);
        let msg = marker_array(&world_shapes(world), stamp);
        self.put("/cogent/scene", stamp, &msg)
    }
}

/// `metadata.yaml` of a one-file rosbag2 (version 5, MCAP storage), as `ros2 bag record -s
/// mcap` writes it.
fn bag_metadata(file: &Path, stats: &RecordingStats, channels: &[Channel]) -> String {
    let name = file.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    let duration = stats.end_ns.saturating_sub(stats.start_ns);
    let total: u64 = stats.counts.values().sum();
    let q = |s: &str| serde_json::to_string(s).unwrap_or_else(|_| "\"\"".into());
    let mut y = String::new();
    y.push_str("rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: mcap\n");
    y.push_str(&format!("  duration:\n    nanoseconds: {duration}\n"));
    y.push_str(&format!("  starting_time:\n    nanoseconds_since_epoch: {}\n", stats.start_ns));
    y.push_str(&format!("  message_count: {total}\n  topics_with_message_count:\n"));
    for t in channels {
        let n = stats.counts.get(&t.name).copied().unwrap_or(0);
        y.push_str(&format!(
            "    - topic_metadata:\n        name: {}\n        type: {}\n        serialization_format: cdr\n        offered_qos_profiles: {}\n      message_count: {n}\n",
            q(&t.name),
            q(t.ros_type),
            q(&offered_qos_profiles(t.transient_local))
        ));
    }
    y.push_str("  compression_format: \"\"\n  compression_mode: \"\"\n");
    y.push_str(&format!("  relative_file_paths:\n    - {}\n", q(&name)));
    y.push_str(&format!(
        "  files:\n    - path: {}\n      starting_time:\n        nanoseconds_since_epoch: {}\n      duration:\n        nanoseconds: {duration}\n      message_count: {total}\n",
        q(&name),
        stats.start_ns
    ));
    y
}

/// One decoded `/joint_states` sample.
#[derive(Clone, Debug, PartialEq)]
pub struct TrajectorySample {
    /// Sim time (s) since the recording started.
    pub time: f64,
    pub names: Vec<String>,
    pub position: Vec<f64>,
}

/// One recorded gripper command.
#[derive(Clone, Debug, PartialEq)]
pub struct GripperCommand {
    /// Sim time (s) since the recording started.
    pub time: f64,
    /// Opening between the pads (m).
    pub width: f64,
    pub duration: f64,
    pub max_effort: f64,
    /// The opening measured once the motion's time was up (m): the object's width when
    /// the fingers closed on one.
    pub reached_width: f64,
}

/// What a run log holds, read back.
#[derive(Clone, Debug, Default)]
pub struct RunLog {
    pub joint_states: Vec<TrajectorySample>,
    pub plan_events: Vec<PlanEvent>,
    pub gripper_commands: Vec<GripperCommand>,
    /// Number of `/tf` messages.
    pub tf_messages: usize,
    /// The recording's epoch (ns since the Unix epoch), from its `cogent` metadata.
    pub epoch_ns: u64,
}

impl RunLog {
    /// The run's outcome (`completed` or `failed`) from its last plan event, if recorded.
    pub fn outcome(&self) -> Option<&str> {
        self.plan_events.iter().rev().find(|e| e.event == "outcome").map(|e| e.outcome.as_str())
    }
}

/// Reads the joint trajectory, gripper commands and plan events of a run's MCAP file.
pub fn read_run_log(bytes: &[u8]) -> Result<RunLog, SimError> {
    let mut log = RunLog::default();
    if let Ok(Some(summary)) = mcap::Summary::read(bytes) {
        for idx in &summary.metadata_indexes {
            if idx.name == "cogent" {
                if let Ok(m) = mcap::read::metadata(bytes, idx) {
                    log.epoch_ns =
                        m.metadata.get("epoch_ns").and_then(|v| v.parse().ok()).unwrap_or(0);
                }
            }
        }
    }
    let epoch = log.epoch_ns;
    let secs = |t: &TimeMsg| t.nanos().saturating_sub(epoch) as f64 * 1e-9;
    let mut widths: Vec<(f64, f64)> = Vec::new();
    for msg in mcap::MessageStream::new(bytes)? {
        let msg = msg?;
        match msg.channel.topic.as_str() {
            "/joint_states" => {
                let js: JointStateMsg = decode_cdr(&msg.data)?;
                log.joint_states.push(TrajectorySample {
                    time: secs(&js.header.stamp),
                    names: js.name,
                    position: js.position,
                });
            }
            "/cogent/plan" => {
                let ev: PlanEventMsg = decode_cdr(&msg.data)?;
                log.plan_events.push(PlanEvent {
                    event: ev.phase,
                    step: ev.step.max(0) as usize,
                    action: ev.action,
                    args: ev.args,
                    sim_time: secs(&ev.header.stamp),
                    facts: ev.facts,
                    missing: ev.missing,
                    unexpected: ev.unexpected,
                    notes: ev.notes,
                    attempt: ev.attempt,
                    outcome: ev.outcome,
                });
            }
            "/cogent/gripper_command" => {
                let c: GripperCommandMsg = decode_cdr(&msg.data)?;
                log.gripper_commands.push(GripperCommand {
                    time: secs(&c.header.stamp),
                    width: c.width,
                    duration: c.duration,
                    max_effort: c.max_effort,
                    reached_width: c.width,
                });
            }
            "/cogent/gripper" => {
                let g: GripperStateMsg = decode_cdr(&msg.data)?;
                widths.push((secs(&g.header.stamp), g.width));
            }
            "/tf" => log.tf_messages += 1,
            _ => {}
        }
    }
    for c in &mut log.gripper_commands {
        let done = c.time + c.duration;
        if let Some((_, w)) = widths.iter().find(|(t, _)| *t >= done - 1e-9) {
            c.reached_width = *w;
        }
    }
    Ok(log)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cameras_are_recorded_at_their_rate_with_static_optical_frames() {
        let Ok(scene) = crate::sim::Scene::cube_tabletop() else { panic!("scene") };
        let Ok(mut world) = SimWorld::new(scene) else { panic!("world") };
        let Ok(rec) = RunRecorder::in_memory_with(&world, LogOptions { camera_hz: 2.0 }) else {
            panic!("recorder")
        };
        // 1.2 s of sim time with /tf at 20 Hz: frames at 0, 0.5 and 1.0 s, then one at the end.
        for i in 0..1200 {
            world.step();
            if i % 50 == 49 {
                if let Err(e) = rec.tf(&world) {
                    panic!("{e}");
                }
            }
        }
        let end = RunEnd { completed: true, ..RunEnd::default() };
        let r = match rec.finish(&world, &end) {
            Ok(r) => r,
            Err(e) => panic!("{e}"),
        };
        let counts = &r.stats.counts;
        assert_eq!(counts.get("/camera/overview/image/compressed"), Some(&4), "{counts:?}");
        assert_eq!(counts.get("/camera/hand/camera_info"), Some(&4), "{counts:?}");
        assert_eq!(r.stats.camera_frames, 8);
        let Some(bytes) = r.bytes else { panic!("no bytes") };
        let mut images = 0;
        let mut statics = Vec::new();
        for msg in mcap::MessageStream::new(&bytes).into_iter().flatten().flatten() {
            match msg.channel.topic.as_str() {
                "/camera/hand/image/compressed" => {
                    let Ok(m) = decode_cdr::<CompressedImageMsg>(&msg.data) else { panic!() };
                    let Ok(img) = image::load_from_memory(&m.data) else { panic!("not a PNG") };
                    assert_eq!((img.width(), img.height(), m.format.as_str()), (640, 480, "png"));
                    assert_eq!(m.header.frame_id, "camera_hand_optical");
                    images += 1;
                }
                "/tf_static" => {
                    let Ok(m) = decode_cdr::<TfMessageMsg>(&msg.data) else { panic!() };
                    statics = m.transforms;
                }
                _ => {}
            }
        }
        assert_eq!(images, 4);
        let parent = |child: &str| {
            statics.iter().find(|t| t.child_frame_id == child).map(|t| t.header.frame_id.clone())
        };
        assert_eq!(parent("camera_hand_link").as_deref(), Some("panda_hand"));
        assert_eq!(parent("camera_overview_link").as_deref(), Some("world"));
        assert_eq!(parent("camera_overview_optical").as_deref(), Some("camera_overview_link"));
        // Link then optical composes to the scene's optical pose.
        let Some(spec) = world.scene.camera("overview") else { panic!("no overview") };
        let Ok(frames) = camera_frames(&spec) else { panic!("frames") };
        let Ok(want) = spec.pose_in_mount() else { panic!("pose") };
        let got = frames[0].transform * frames[1].transform;
        assert!((got.translation.vector - want.translation.vector).norm() < 1e-12);
        assert!(got.rotation.angle_to(&want.rotation) < 1e-9);
        // The optical z axis is the link's x axis.
        let z = frames[1].transform.rotation * nalgebra::Vector3::z();
        assert!((z - nalgebra::Vector3::x()).norm() < 1e-12);
        assert!(LogOptions { camera_hz: -1.0 }.check().is_err());
        assert!(LogOptions { camera_hz: f64::NAN }.check().is_err());
    }

    #[test]
    fn qos_profiles_mark_latched_topics_transient_local() {
        assert!(offered_qos_profiles(true).contains("durability: 1\n"));
        assert!(offered_qos_profiles(false).contains("durability: 2\n"));
        assert!(TOPICS.iter().all(|t| schema(t.ros_type).is_some()), "a topic lacks a schema");
    }
}
