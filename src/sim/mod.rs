//! Franka Panda simulation on rapier3d: the robot model, kinematics, a tabletop scene as data,
//! skills that turn symbolic actions into motion, an executor that runs a plan in sim time
//! while perceiving facts off the world, an MCAP log with ROS 2 schemas, and a ROS 2 export.
//!
//! Data flow: a plan (`Vec<Step>`) and a [`SkillTable`] go into [`run_plan`] (synchronous) or
//! [`spawn_execution`] (background thread streaming [`SimEvent`]s). Each step's skill is
//! compiled against the current world into joint trajectories and gripper events, tracked by
//! the joint motors at 1 kHz; afterwards [`perception::perceive`] reads PDDL atoms off the
//! rapier state and compares them with what the plan expected.

pub mod appearance;
pub mod camera;
pub mod executor;
pub mod kinematics;
pub mod mcap_log;
pub mod monitor;
pub mod perception;
pub mod plan_file;
pub mod randomize;
pub mod render;
pub mod robot;
pub mod ros2;
pub mod ros2_export;
pub mod scene;
pub mod seen_truth;
pub mod skills;
pub mod state_guard;
pub mod world;

pub use executor::{
    run_plan, spawn_execution, CancelToken, Outcome, Perturbation, RunOptions, SimEvent,
    SimJoinHandle, SimReport, StepReport,
};
pub use monitor::{expectations, goal_atoms};
pub use perception::{compare_facts, perceive, FactDiff};
pub use plan_file::{parse_plan, Step};
pub use scene::Scene;
pub use skills::{SkillKind, SkillTable};
pub use world::SimWorld;

use std::path::PathBuf;

/// Errors of the simulation layer.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("invalid {what}: {message}")]
    Data { what: String, message: String },
    #[error("robot model: {0}")]
    Robot(String),
    #[error("step {step} ({action}): {message}")]
    Skill { step: usize, action: String, message: String },
    #[error("MCAP: {0}")]
    Mcap(String),
    #[error("CDR encoding: {0}")]
    Cdr(String),
    #[error("plan file line {line}: {message}")]
    PlanSyntax { line: usize, message: String },
}

impl From<mcap::McapError> for SimError {
    fn from(e: mcap::McapError) -> Self {
        SimError::Mcap(e.to_string())
    }
}

impl From<cdr_encoding::Error> for SimError {
    fn from(e: cdr_encoding::Error) -> Self {
        SimError::Cdr(e.to_string())
    }
}
