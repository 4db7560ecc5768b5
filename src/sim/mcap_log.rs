//! The run log: an MCAP file that Foxglove and rosbag2 (MCAP storage) can open.
//!
//! - `/joint_states`: `sensor_msgs/msg/JointState`, `ros2msg` schema, CDR (little endian,
//!   with the 4-byte encapsulation header) through `cdr-encoding`;
//! - `/tf`: `tf2_msgs/msg/TFMessage`, every link and cube as a child of `world`;
//! - `/cogent/plan`: JSON events (action start and end, perceived facts).
//!
//! Log and publish times are sim time in nanoseconds.

use super::SimError;
use byteorder::LittleEndian;
use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

const SEP: &str =
    "================================================================================";

/// ros2msg schema text of `sensor_msgs/msg/JointState` with its dependencies.
pub fn joint_state_schema() -> String {
    format!(
        "std_msgs/Header header\n\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n\n{SEP}\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n\n{SEP}\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
    )
}

/// ros2msg schema text of `tf2_msgs/msg/TFMessage` with its dependencies.
pub fn tf_message_schema() -> String {
    format!(
        "geometry_msgs/TransformStamped[] transforms\n\n{SEP}\nMSG: geometry_msgs/TransformStamped\nstd_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n\n{SEP}\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n\n{SEP}\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n\n{SEP}\nMSG: geometry_msgs/Transform\ngeometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n\n{SEP}\nMSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n\n{SEP}\nMSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
    )
}

const PLAN_EVENT_SCHEMA: &str = r#"{"type":"object","properties":{"event":{"type":"string"},"step":{"type":"integer"},"action":{"type":"string"},"args":{"type":"array","items":{"type":"string"}},"sim_time":{"type":"number"},"facts":{"type":"array","items":{"type":"string"}},"missing":{"type":"array","items":{"type":"string"}},"notes":{"type":"array","items":{"type":"string"}}}}"#;

/// `builtin_interfaces/Time`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TimeMsg {
    pub sec: i32,
    pub nanosec: u32,
}

impl TimeMsg {
    /// From nanoseconds.
    pub fn from_nanos(ns: u64) -> Self {
        TimeMsg { sec: (ns / 1_000_000_000) as i32, nanosec: (ns % 1_000_000_000) as u32 }
    }
    /// To seconds.
    pub fn seconds(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }
}

/// `std_msgs/Header`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct HeaderMsg {
    pub stamp: TimeMsg,
    pub frame_id: String,
}

/// `sensor_msgs/msg/JointState`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointStateMsg {
    pub header: HeaderMsg,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}

/// `geometry_msgs/Vector3`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3Msg {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `geometry_msgs/Quaternion`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct QuaternionMsg {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

/// `geometry_msgs/Transform`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformMsg {
    pub translation: Vector3Msg,
    pub rotation: QuaternionMsg,
}

/// `geometry_msgs/TransformStamped`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStampedMsg {
    pub header: HeaderMsg,
    pub child_frame_id: String,
    pub transform: TransformMsg,
}

/// `tf2_msgs/msg/TFMessage`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TfMessageMsg {
    pub transforms: Vec<TransformStampedMsg>,
}

/// CDR little-endian encapsulation header.
const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Serialises a message as ROS 2 CDR (encapsulation header + little-endian payload).
pub fn encode_cdr<T: Serialize>(msg: &T) -> Result<Vec<u8>, SimError> {
    let mut out = CDR_LE_HEADER.to_vec();
    out.extend(cdr_encoding::to_vec::<T, LittleEndian>(msg)?);
    Ok(out)
}

/// Decodes a ROS 2 CDR message written by [`encode_cdr`] (little endian only).
pub fn decode_cdr<T: for<'de> Deserialize<'de>>(data: &[u8]) -> Result<T, SimError> {
    match data {
        [0x00, 0x01, _, _, rest @ ..] => Ok(cdr_encoding::from_bytes::<T, LittleEndian>(rest)?.0),
        _ => Err(SimError::Cdr("not a little-endian CDR message".into())),
    }
}

/// A JSON event on `/cogent/plan`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlanEvent {
    /// `start`, `end`, `perceived`, `mismatch` or `finished`.
    pub event: String,
    pub step: usize,
    pub action: String,
    pub args: Vec<String>,
    pub sim_time: f64,
    #[serde(default)]
    pub facts: Vec<String>,
    #[serde(default)]
    pub missing: Vec<String>,
    #[serde(default)]
    pub notes: Vec<String>,
}

/// Writes a run's MCAP file.
pub struct McapLog {
    writer: mcap::Writer<BufWriter<File>>,
    joint_states: u16,
    tf: u16,
    plan: u16,
    seq: u32,
}

fn nanos(t: f64) -> u64 {
    (t.max(0.0) * 1e9).round() as u64
}

impl McapLog {
    /// Creates the file and registers the three channels.
    pub fn create(path: &Path) -> Result<McapLog, SimError> {
        let file = File::create(path)
            .map_err(|source| SimError::Io { path: path.to_path_buf(), source })?;
        let mut writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library("cogent")
            .create(BufWriter::new(file))?;
        let js = writer.add_schema(
            "sensor_msgs/msg/JointState",
            "ros2msg",
            joint_state_schema().as_bytes(),
        )?;
        let tfs = writer.add_schema(
            "tf2_msgs/msg/TFMessage",
            "ros2msg",
            tf_message_schema().as_bytes(),
        )?;
        let ps =
            writer.add_schema("cogent/PlanEvent", "jsonschema", PLAN_EVENT_SCHEMA.as_bytes())?;
        let meta = BTreeMap::new();
        let joint_states = writer.add_channel(js, "/joint_states", "cdr", &meta)?;
        let tf = writer.add_channel(tfs, "/tf", "cdr", &meta)?;
        let plan = writer.add_channel(ps, "/cogent/plan", "json", &meta)?;
        Ok(McapLog { writer, joint_states, tf, plan, seq: 0 })
    }

    fn write(&mut self, channel: u16, t: f64, data: &[u8]) -> Result<(), SimError> {
        self.seq = self.seq.wrapping_add(1);
        let ns = nanos(t);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.seq,
            log_time: ns,
            publish_time: ns,
        };
        self.writer.write_to_known_channel(&header, data)?;
        Ok(())
    }

    /// Logs a joint state at sim time `t`.
    pub fn joint_state(
        &mut self,
        t: f64,
        names: &[String],
        position: &[f64],
        velocity: &[f64],
        effort: &[f64],
    ) -> Result<(), SimError> {
        let msg = JointStateMsg {
            header: HeaderMsg { stamp: TimeMsg::from_nanos(nanos(t)), frame_id: String::new() },
            name: names.to_vec(),
            position: position.to_vec(),
            velocity: velocity.to_vec(),
            effort: effort.to_vec(),
        };
        let data = encode_cdr(&msg)?;
        self.write(self.joint_states, t, &data)
    }

    /// Logs world poses of named frames at sim time `t`.
    pub fn tf(&mut self, t: f64, frames: &[(String, Isometry3<f64>)]) -> Result<(), SimError> {
        let stamp = TimeMsg::from_nanos(nanos(t));
        let transforms = frames
            .iter()
            .map(|(name, pose)| {
                let p = pose.translation.vector;
                let q = pose.rotation.quaternion();
                TransformStampedMsg {
                    header: HeaderMsg { stamp, frame_id: "world".into() },
                    child_frame_id: name.clone(),
                    transform: TransformMsg {
                        translation: Vector3Msg { x: p.x, y: p.y, z: p.z },
                        rotation: QuaternionMsg { x: q.i, y: q.j, z: q.k, w: q.w },
                    },
                }
            })
            .collect();
        let data = encode_cdr(&TfMessageMsg { transforms })?;
        self.write(self.tf, t, &data)
    }

    /// Logs a plan event.
    pub fn plan_event(&mut self, ev: &PlanEvent) -> Result<(), SimError> {
        let data = serde_json::to_vec(ev).map_err(|e| SimError::Mcap(e.to_string()))?;
        self.write(self.plan, ev.sim_time, &data)
    }

    /// Writes the summary and closes the file.
    pub fn finish(mut self) -> Result<(), SimError> {
        self.writer.finish()?;
        Ok(())
    }
}

/// One decoded `/joint_states` sample.
#[derive(Clone, Debug, PartialEq)]
pub struct TrajectorySample {
    pub time: f64,
    pub names: Vec<String>,
    pub position: Vec<f64>,
}

/// What a run log holds, read back.
#[derive(Clone, Debug, Default)]
pub struct RunLog {
    pub joint_states: Vec<TrajectorySample>,
    pub plan_events: Vec<PlanEvent>,
    /// Number of `/tf` messages.
    pub tf_messages: usize,
}

/// Reads the joint trajectory and plan events of a run's MCAP file.
pub fn read_run_log(bytes: &[u8]) -> Result<RunLog, SimError> {
    let mut log = RunLog::default();
    for msg in mcap::MessageStream::new(bytes)? {
        let msg = msg?;
        match msg.channel.topic.as_str() {
            "/joint_states" => {
                let js: JointStateMsg = decode_cdr(&msg.data)?;
                log.joint_states.push(TrajectorySample {
                    time: js.header.stamp.seconds(),
                    names: js.name,
                    position: js.position,
                });
            }
            "/cogent/plan" => {
                let ev: PlanEvent =
                    serde_json::from_slice(&msg.data).map_err(|e| SimError::Mcap(e.to_string()))?;
                log.plan_events.push(ev);
            }
            "/tf" => log.tf_messages += 1,
            _ => {}
        }
    }
    Ok(log)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_state_round_trips_through_cdr() {
        let msg = JointStateMsg {
            header: HeaderMsg { stamp: TimeMsg { sec: 3, nanosec: 5 }, frame_id: "".into() },
            name: vec!["a".into(), "bc".into()],
            position: vec![0.5, -1.0],
            velocity: vec![0.0, 0.1],
            effort: vec![],
        };
        let bytes = match encode_cdr(&msg) {
            Ok(b) => b,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(&bytes[..4], &CDR_LE_HEADER);
        // sec (4) + nanosec (4) + frame_id length (4) + "\0" (1) ...
        assert_eq!(&bytes[4..8], &3i32.to_le_bytes());
        let back: JointStateMsg = match decode_cdr(&bytes) {
            Ok(m) => m,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(back, msg);
    }
}
