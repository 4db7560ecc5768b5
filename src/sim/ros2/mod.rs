//! ROS 2 side of the simulator: message types with their `ros2msg` definitions and CDR,
//! the robot model as `/robot_description` and `/tf` see it, and the scene as markers.

pub mod markers;
pub mod msgs;
pub mod robot_model;
