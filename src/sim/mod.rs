//! Franka Panda simulation on rapier3d: the robot model, kinematics, a tabletop scene as data,
//! skills that turn symbolic actions into motion, an executor that runs a plan in sim time
//! while perceiving facts off the world, an MCAP log with ROS 2 schemas, and a ROS 2 export.
//!
//! Data flow: a validated plan (`Vec<PlanStep>`) and a [`SkillTable`] go into [`run_task`]
//! (synchronous) or [`spawn_task`] (background thread streaming [`SimEvent`]s). Before each
//! step [`perception::perceive`] reads PDDL atoms off the rapier state and the step's kernel
//! (what the rest of the plan still needs, [`monitor::kernels`]) is checked on them; the
//! step's skill is then compiled against the current world into joint trajectories and
//! gripper events, tracked by the joint motors at 1 kHz. A failed kernel re-plans from the
//! perceived state, a bounded number of times.

pub mod appearance;
pub mod binding;
pub mod camera;
pub mod executor;
pub mod household;
pub mod kinematics;
pub mod kitchen;
pub mod mcap_log;
pub mod monitor;
pub mod perception;
pub mod randomize;
pub mod render;
pub mod robot;
pub mod ros2;
pub mod ros2_export;
pub mod run;
pub mod scene;
pub mod seen_truth;
pub mod shoot;
pub mod skills;
pub mod state_guard;
pub mod timing;
pub mod world;

pub use binding::Binding;
pub use executor::{
    execute, run_plan, CancelToken, Outcome, Perturbation, RunOptions, SimEvent, SimReport,
    StepReport,
};
pub use monitor::{goal_atoms, kernels};
pub use perception::{check_kernel, perceive, FactCheck, KernelCheck};
pub use run::{run_task, spawn_task, RunConfig, RunOutcome, TaskJoinHandle, TaskReport};
pub use scene::Scene;
pub use skills::{SkillKind, SkillTable};
pub use world::SimWorld;

use std::path::PathBuf;

/// Errors of the simulation layer.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The reason is in the message, not a source as well: an error chain printed whole
    /// would say it twice.
    #[error("cannot read {path}: {reason}")]
    Io { path: PathBuf, reason: std::io::Error },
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
