//! The ROS 2 messages the run log carries: serde structs in field order (CDR through
//! `cdr-encoding`) and their `ros2msg` definitions, concatenated with their dependencies in
//! the form rosbag2 and Foxglove write (a `====` line and `MSG: pkg/Type` before each
//! dependency).

use crate::sim::SimError;
use byteorder::LittleEndian;
use serde::{Deserialize, Serialize};

/// The ros2msg text of one type and the types it refers to.
struct Def {
    name: &'static str,
    text: &'static str,
    deps: &'static [&'static str],
}

const DEFS: &[Def] = &[
    Def { name: "builtin_interfaces/Time", text: "int32 sec\nuint32 nanosec\n", deps: &[] },
    Def { name: "builtin_interfaces/Duration", text: "int32 sec\nuint32 nanosec\n", deps: &[] },
    Def {
        name: "std_msgs/Header",
        text: "builtin_interfaces/Time stamp\nstring frame_id\n",
        deps: &["builtin_interfaces/Time"],
    },
    Def { name: "std_msgs/String", text: "string data\n", deps: &[] },
    Def {
        name: "std_msgs/ColorRGBA",
        text: "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n",
        deps: &[],
    },
    Def { name: "geometry_msgs/Vector3", text: "float64 x\nfloat64 y\nfloat64 z\n", deps: &[] },
    Def { name: "geometry_msgs/Point", text: "float64 x\nfloat64 y\nfloat64 z\n", deps: &[] },
    Def {
        name: "geometry_msgs/Quaternion",
        text: "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
        deps: &[],
    },
    Def {
        name: "geometry_msgs/Pose",
        text: "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
        deps: &["geometry_msgs/Point", "geometry_msgs/Quaternion"],
    },
    Def {
        name: "geometry_msgs/Transform",
        text: "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n",
        deps: &["geometry_msgs/Vector3", "geometry_msgs/Quaternion"],
    },
    Def {
        name: "geometry_msgs/TransformStamped",
        text: "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n",
        deps: &["std_msgs/Header", "geometry_msgs/Transform"],
    },
    Def {
        name: "tf2_msgs/TFMessage",
        text: "geometry_msgs/TransformStamped[] transforms\n",
        deps: &["geometry_msgs/TransformStamped"],
    },
    Def {
        name: "sensor_msgs/JointState",
        text: "std_msgs/Header header\n\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
        deps: &["std_msgs/Header"],
    },
    Def {
        name: "sensor_msgs/CompressedImage",
        text: "std_msgs/Header header\nstring format\nuint8[] data\n",
        deps: &["std_msgs/Header"],
    },
    Def {
        name: "sensor_msgs/RegionOfInterest",
        text: "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n",
        deps: &[],
    },
    Def {
        name: "sensor_msgs/CameraInfo",
        text: "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\nfloat64[] d\nfloat64[9] k\nfloat64[9] r\nfloat64[12] p\nuint32 binning_x\nuint32 binning_y\nsensor_msgs/RegionOfInterest roi\n",
        deps: &["std_msgs/Header", "sensor_msgs/RegionOfInterest"],
    },
    Def {
        name: "rosgraph_msgs/Clock",
        text: "builtin_interfaces/Time clock\n",
        deps: &["builtin_interfaces/Time"],
    },
    Def { name: "visualization_msgs/UVCoordinate", text: "float32 u\nfloat32 v\n", deps: &[] },
    Def {
        name: "visualization_msgs/MeshFile",
        text: "string filename\nuint8[] data\n",
        deps: &[],
    },
    Def {
        name: "visualization_msgs/Marker",
        text: "int32 ARROW=0\nint32 CUBE=1\nint32 SPHERE=2\nint32 CYLINDER=3\nint32 LINE_STRIP=4\nint32 LINE_LIST=5\nint32 CUBE_LIST=6\nint32 SPHERE_LIST=7\nint32 POINTS=8\nint32 TEXT_VIEW_FACING=9\nint32 MESH_RESOURCE=10\nint32 TRIANGLE_LIST=11\nint32 ADD=0\nint32 MODIFY=0\nint32 DELETE=2\nint32 DELETEALL=3\n\nstd_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\ngeometry_msgs/Pose pose\ngeometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\nbuiltin_interfaces/Duration lifetime\nbool frame_locked\ngeometry_msgs/Point[] points\nstd_msgs/ColorRGBA[] colors\nstring texture_resource\nsensor_msgs/CompressedImage texture\nvisualization_msgs/UVCoordinate[] uv_coordinates\nstring text\nstring mesh_resource\nvisualization_msgs/MeshFile mesh_file\nbool mesh_use_embedded_materials\n",
        deps: &[
            "std_msgs/Header",
            "geometry_msgs/Pose",
            "geometry_msgs/Vector3",
            "std_msgs/ColorRGBA",
            "builtin_interfaces/Duration",
            "geometry_msgs/Point",
            "sensor_msgs/CompressedImage",
            "visualization_msgs/UVCoordinate",
            "visualization_msgs/MeshFile",
        ],
    },
    Def {
        name: "visualization_msgs/MarkerArray",
        text: "visualization_msgs/Marker[] markers\n",
        deps: &["visualization_msgs/Marker"],
    },
    Def {
        name: "cogent_msgs/PlanEvent",
        text: "# One event of a plan's execution: phase is attempt (a plan starts), start or end of a\n# step, mismatch (perception disagreed after the step), or outcome (the run's last event).\nstd_msgs/Header header\nuint32 attempt\nstring phase\n# Step index within the attempt's plan; -1 when the event is not about one step.\nint32 step\nstring action\nstring[] args\n# Facts perceived after the step (end, mismatch, outcome), or the plan's steps (attempt).\nstring[] facts\nstring[] missing\nstring[] unexpected\nstring[] notes\n# On the outcome event: completed, or failed; empty otherwise.\nstring outcome\n",
        deps: &["std_msgs/Header"],
    },
    Def {
        name: "cogent_msgs/GripperState",
        text: "# The Panda hand: opening between the finger pads (m), the fingers' summed force (N),\n# the commanded opening (m) and the object held, if any.\nstd_msgs/Header header\nfloat64 width\nfloat64 effort\nfloat64 command_width\nstring held\n",
        deps: &["std_msgs/Header"],
    },
    Def {
        name: "cogent_msgs/GripperCommand",
        text: "# A gripper motion as the skill commanded it: to width (m) in duration (s).\nstd_msgs/Header header\nfloat64 width\nfloat64 duration\nfloat64 max_effort\n",
        deps: &["std_msgs/Header"],
    },
];

const SEP: &str =
    "================================================================================";

/// The `ros2msg` schema text of `pkg/msg/Type` (or `pkg/Type`), dependencies included.
pub fn schema(type_name: &str) -> Option<String> {
    let short = type_name.replacen("/msg/", "/", 1);
    let root = DEFS.iter().find(|d| d.name == short)?;
    let mut order: Vec<&'static str> = Vec::new();
    fn visit(name: &'static str, order: &mut Vec<&'static str>) {
        if order.contains(&name) {
            return;
        }
        order.push(name);
        if let Some(d) = DEFS.iter().find(|d| d.name == name) {
            for dep in d.deps {
                visit(dep, order);
            }
        }
    }
    for dep in root.deps {
        visit(dep, &mut order);
    }
    let mut out = root.text.to_string();
    for name in order {
        if let Some(d) = DEFS.iter().find(|d| d.name == name) {
            out.push_str(&format!("\n{SEP}\nMSG: {}\n{}", d.name, d.text));
        }
    }
    Some(out)
}

/// `builtin_interfaces/Time`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TimeMsg {
    pub sec: i32,
    pub nanosec: u32,
}

impl TimeMsg {
    /// From nanoseconds since the epoch.
    pub fn from_nanos(ns: u64) -> Self {
        TimeMsg { sec: (ns / 1_000_000_000) as i32, nanosec: (ns % 1_000_000_000) as u32 }
    }
    /// Nanoseconds since the epoch.
    pub fn nanos(&self) -> u64 {
        self.sec.max(0) as u64 * 1_000_000_000 + self.nanosec as u64
    }
}

/// `builtin_interfaces/Duration`.
pub type DurationMsg = TimeMsg;

/// `std_msgs/Header`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct HeaderMsg {
    pub stamp: TimeMsg,
    pub frame_id: String,
}

/// `std_msgs/String`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StringMsg {
    pub data: String,
}

/// `std_msgs/ColorRGBA`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ColorRgbaMsg {
    pub r: f32,
    pub g: f32,
    pub b: f32,
    pub a: f32,
}

/// `geometry_msgs/Vector3` (also `Point`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3Msg {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `geometry_msgs/Quaternion`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct QuaternionMsg {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Default for QuaternionMsg {
    fn default() -> Self {
        QuaternionMsg { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }
    }
}

/// `geometry_msgs/Pose`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseMsg {
    pub position: Vector3Msg,
    pub orientation: QuaternionMsg,
}

/// `geometry_msgs/Transform`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformMsg {
    pub translation: Vector3Msg,
    pub rotation: QuaternionMsg,
}

impl TransformMsg {
    /// From an isometry.
    pub fn from_iso(p: &nalgebra::Isometry3<f64>) -> Self {
        let t = p.translation.vector;
        let q = p.rotation.quaternion();
        TransformMsg {
            translation: Vector3Msg { x: t.x, y: t.y, z: t.z },
            rotation: QuaternionMsg { x: q.i, y: q.j, z: q.k, w: q.w },
        }
    }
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

/// `sensor_msgs/msg/JointState`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointStateMsg {
    pub header: HeaderMsg,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}

/// `rosgraph_msgs/msg/Clock`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ClockMsg {
    pub clock: TimeMsg,
}

/// `sensor_msgs/msg/CompressedImage`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CompressedImageMsg {
    pub header: HeaderMsg,
    pub format: String,
    pub data: Vec<u8>,
}

/// `sensor_msgs/msg/RegionOfInterest`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RegionOfInterestMsg {
    pub x_offset: u32,
    pub y_offset: u32,
    pub height: u32,
    pub width: u32,
    pub do_rectify: bool,
}

/// `sensor_msgs/msg/CameraInfo` (fixed-size `k`, `r`, `p` are CDR arrays without a length).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CameraInfoMsg {
    pub header: HeaderMsg,
    pub height: u32,
    pub width: u32,
    pub distortion_model: String,
    pub d: Vec<f64>,
    pub k: [f64; 9],
    pub r: [f64; 9],
    pub p: [f64; 12],
    pub binning_x: u32,
    pub binning_y: u32,
    pub roi: RegionOfInterestMsg,
}

/// `visualization_msgs/msg/UVCoordinate`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UvCoordinateMsg {
    pub u: f32,
    pub v: f32,
}

/// `visualization_msgs/msg/MeshFile`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MeshFileMsg {
    pub filename: String,
    pub data: Vec<u8>,
}

/// `visualization_msgs/msg/Marker` (Humble and later: with the texture and mesh-file fields).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MarkerMsg {
    pub header: HeaderMsg,
    pub ns: String,
    pub id: i32,
    #[serde(rename = "type")]
    pub kind: i32,
    pub action: i32,
    pub pose: PoseMsg,
    pub scale: Vector3Msg,
    pub color: ColorRgbaMsg,
    pub lifetime: DurationMsg,
    pub frame_locked: bool,
    pub points: Vec<Vector3Msg>,
    pub colors: Vec<ColorRgbaMsg>,
    pub texture_resource: String,
    pub texture: CompressedImageMsg,
    pub uv_coordinates: Vec<UvCoordinateMsg>,
    pub text: String,
    pub mesh_resource: String,
    pub mesh_file: MeshFileMsg,
    pub mesh_use_embedded_materials: bool,
}

/// Marker types used here.
pub mod marker_type {
    pub const CUBE: i32 = 1;
    pub const SPHERE: i32 = 2;
    pub const CYLINDER: i32 = 3;
}

/// `visualization_msgs/msg/MarkerArray`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MarkerArrayMsg {
    pub markers: Vec<MarkerMsg>,
}

/// `cogent_msgs/msg/PlanEvent`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlanEventMsg {
    pub header: HeaderMsg,
    pub attempt: u32,
    pub phase: String,
    pub step: i32,
    pub action: String,
    pub args: Vec<String>,
    pub facts: Vec<String>,
    pub missing: Vec<String>,
    pub unexpected: Vec<String>,
    pub notes: Vec<String>,
    pub outcome: String,
}

/// `cogent_msgs/msg/GripperState`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GripperStateMsg {
    pub header: HeaderMsg,
    pub width: f64,
    pub effort: f64,
    pub command_width: f64,
    pub held: String,
}

/// `cogent_msgs/msg/GripperCommand`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GripperCommandMsg {
    pub header: HeaderMsg,
    pub width: f64,
    pub duration: f64,
    pub max_effort: f64,
}

/// CDR little-endian encapsulation header.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Serialises a message as ROS 2 CDR (encapsulation header + little-endian payload).
pub fn encode_cdr<T: Serialize>(msg: &T) -> Result<Vec<u8>, SimError> {
    let mut out = CDR_LE_HEADER.to_vec();
    out.extend(cdr_encoding::to_vec::<T, LittleEndian>(msg)?);
    Ok(out)
}

/// Decodes a little-endian ROS 2 CDR message.
pub fn decode_cdr<T: for<'de> Deserialize<'de>>(data: &[u8]) -> Result<T, SimError> {
    match data {
        [0x00, 0x01, _, _, rest @ ..] => Ok(cdr_encoding::from_bytes::<T, LittleEndian>(rest)?.0),
        _ => Err(SimError::Cdr("not a little-endian CDR message".into())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schemas_list_each_dependency_once() {
        let Some(s) = schema("visualization_msgs/msg/MarkerArray") else {
            panic!("no MarkerArray schema")
        };
        assert!(s.starts_with("visualization_msgs/Marker[] markers\n"));
        assert_eq!(s.matches("MSG: std_msgs/Header\n").count(), 1);
        assert_eq!(s.matches("MSG: builtin_interfaces/Time\n").count(), 1);
        assert!(s.contains("MSG: visualization_msgs/MeshFile\n"));
        assert!(schema("cogent_msgs/msg/Nothing").is_none());
    }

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
        assert_eq!(&bytes[4..8], &3i32.to_le_bytes());
        let back: JointStateMsg = match decode_cdr(&bytes) {
            Ok(m) => m,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(back, msg);
    }

    #[test]
    fn camera_info_fixed_arrays_carry_no_length() {
        let msg = CameraInfoMsg {
            height: 480,
            width: 640,
            distortion_model: "plumb_bob".into(),
            d: vec![0.0; 5],
            k: [1.0; 9],
            r: [2.0; 9],
            p: [3.0; 12],
            ..CameraInfoMsg::default()
        };
        let bytes = match encode_cdr(&msg) {
            Ok(b) => b,
            Err(e) => panic!("{e}"),
        };
        // header (stamp 8 + empty frame id 5, padded to 16), sizes 8, model 4 + 10 (+2 pad),
        // d 4 + 4 pad + 40, k/r 72 each, p 96, binning 8, roi 17.
        assert_eq!(bytes.len() - 4, 16 + 8 + 16 + 48 + 72 + 72 + 96 + 8 + 17);
        let back: CameraInfoMsg = match decode_cdr(&bytes) {
            Ok(m) => m,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(back, msg);
        let Some(s) = schema("sensor_msgs/msg/CameraInfo") else { panic!("no schema") };
        assert!(s.contains("float64[12] p\n") && s.contains("MSG: sensor_msgs/RegionOfInterest\n"));
    }
}
