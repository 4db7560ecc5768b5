//! Panda kinematics in f64: forward kinematics from Franka's modified Denavit-Hartenberg
//! table, the geometric Jacobian, and damped-least-squares differential inverse kinematics.
//!
//! This is independent of rapier: the physics model is checked against it (see `tests/sim.rs`).

use nalgebra::{Isometry3, Matrix6, Matrix6x1, SMatrix, Translation3, UnitQuaternion, Vector3};

/// Number of arm joints.
pub const ARM_DOF: usize = 7;

/// A joint configuration of the arm.
pub type JointVector = [f64; ARM_DOF];

/// One row of the modified DH table: `T = RotX(alpha) TransX(a) RotZ(theta) TransZ(d)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DhRow {
    pub a: f64,
    pub d: f64,
    pub alpha: f64,
}

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// Franka's published modified-DH parameters, joints 1..7.
pub const PANDA_DH: [DhRow; ARM_DOF] = [
    DhRow { a: 0.0, d: 0.333, alpha: 0.0 },
    DhRow { a: 0.0, d: 0.0, alpha: -FRAC_PI_2 },
    DhRow { a: 0.0, d: 0.316, alpha: FRAC_PI_2 },
    DhRow { a: 0.0825, d: 0.0, alpha: FRAC_PI_2 },
    DhRow { a: -0.0825, d: 0.384, alpha: -FRAC_PI_2 },
    DhRow { a: 0.0, d: 0.0, alpha: FRAC_PI_2 },
    DhRow { a: 0.088, d: 0.0, alpha: FRAC_PI_2 },
];
/// Flange offset along link 7's z axis.
pub const FLANGE_D: f64 = 0.107;
/// The hand is mounted on the flange turned by this angle about z.
pub const HAND_YAW: f64 = -FRAC_PI_4;
/// Tool centre point (between the finger pads) along the hand's z axis.
pub const TCP_OFFSET: f64 = 0.1034;

/// Position limits (rad), lower and upper, from Franka's specification.
pub const Q_MIN: JointVector = [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973];
/// Upper position limits (rad).
pub const Q_MAX: JointVector = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973];
/// Velocity limits (rad/s).
pub const QD_MAX: JointVector = [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61];
/// Acceleration limits (rad/s²).
pub const QDD_MAX: JointVector = [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0];
/// Effort limits (N m).
pub const TAU_MAX: JointVector = [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0];
/// The "ready" configuration: hand pointing down above the table.
pub const Q_READY: JointVector =
    [0.0, -FRAC_PI_4, 0.0, -3.0 * FRAC_PI_4, 0.0, FRAC_PI_2, FRAC_PI_4];

fn dh_transform(row: &DhRow, theta: f64) -> Isometry3<f64> {
    let rot_x = Isometry3::rotation(Vector3::x() * row.alpha);
    let trans_x =
        Isometry3::from_parts(Translation3::new(row.a, 0.0, 0.0), UnitQuaternion::identity());
    let rot_z = Isometry3::rotation(Vector3::z() * theta);
    let trans_z =
        Isometry3::from_parts(Translation3::new(0.0, 0.0, row.d), UnitQuaternion::identity());
    rot_x * trans_x * rot_z * trans_z
}

/// Poses of link frames 1..7 in the base frame.
pub fn link_frames(q: &JointVector) -> [Isometry3<f64>; ARM_DOF] {
    let mut out = [Isometry3::identity(); ARM_DOF];
    let mut t = Isometry3::identity();
    for (i, row) in PANDA_DH.iter().enumerate() {
        t *= dh_transform(row, q[i]);
        out[i] = t;
    }
    out
}

/// The hand frame (the URDF's `panda_hand` link) in the base frame.
pub fn hand_pose(q: &JointVector) -> Isometry3<f64> {
    hand_on(&link_frames(q))
}

/// The hand frame from the link frames ([`link_frames`]) of a configuration.
pub fn hand_on(frames: &[Isometry3<f64>; ARM_DOF]) -> Isometry3<f64> {
    frames[ARM_DOF - 1]
        * Isometry3::from_parts(Translation3::new(0.0, 0.0, FLANGE_D), UnitQuaternion::identity())
        * Isometry3::rotation(Vector3::z() * HAND_YAW)
}

/// The tool centre point in the base frame.
pub fn tcp_pose(q: &JointVector) -> Isometry3<f64> {
    hand_pose(q) * Translation3::new(0.0, 0.0, TCP_OFFSET)
}

/// The 6×7 geometric Jacobian of the TCP (rows: linear velocity, then angular velocity).
pub fn jacobian(q: &JointVector) -> SMatrix<f64, 6, ARM_DOF> {
    let frames = link_frames(q);
    let p = tcp_pose(q).translation.vector;
    let mut j = SMatrix::<f64, 6, ARM_DOF>::zeros();
    for (i, f) in frames.iter().enumerate() {
        let z = f.rotation * Vector3::z();
        let lin = z.cross(&(p - f.translation.vector));
        j.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
        j.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
    }
    j
}

/// Settings of the damped-least-squares solver.
#[derive(Clone, Debug)]
pub struct IkOptions {
    /// Damping λ of `Jᵀ(JJᵀ + λ²I)⁻¹`.
    pub damping: f64,
    /// Largest change of one joint per iteration (rad).
    pub max_step: f64,
    /// Converged when the position error is below this (m)...
    pub pos_tol: f64,
    /// ...and the orientation error below this (rad).
    pub rot_tol: f64,
    /// Iterations per attempt.
    pub max_iters: usize,
    /// Attempts from random seeds after the first one fails.
    pub restarts: usize,
    /// Seed of the restart generator (deterministic).
    pub seed: u64,
}

impl Default for IkOptions {
    fn default() -> Self {
        IkOptions {
            damping: 0.05,
            max_step: 0.2,
            pos_tol: 1e-4,
            rot_tol: 1e-3,
            max_iters: 300,
            restarts: 8,
            seed: 0x5eed_cafe,
        }
    }
}

/// A converged IK solution.
#[derive(Clone, Debug, PartialEq)]
pub struct IkSolution {
    pub q: JointVector,
    pub iterations: usize,
    pub pos_error: f64,
    pub rot_error: f64,
}

/// IK did not converge.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("IK did not converge after {attempts} attempts (best position error {pos_error:.4} m, orientation error {rot_error:.4} rad)")]
pub struct IkError {
    pub attempts: usize,
    pub pos_error: f64,
    pub rot_error: f64,
}

/// Pose error `(position, orientation)` as a 6-vector: target minus current, orientation as
/// the rotation vector of `target · current⁻¹`.
fn pose_error(target: &Isometry3<f64>, current: &Isometry3<f64>) -> Matrix6x1<f64> {
    let dp = target.translation.vector - current.translation.vector;
    let dr = (target.rotation * current.rotation.inverse()).scaled_axis();
    Matrix6x1::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

/// Clamps each joint into `[Q_MIN, Q_MAX]`.
pub fn clamp_to_limits(q: &mut JointVector) {
    for i in 0..ARM_DOF {
        q[i] = q[i].clamp(Q_MIN[i], Q_MAX[i]);
    }
}

fn solve_from(
    target: &Isometry3<f64>,
    seed: JointVector,
    opts: &IkOptions,
) -> (JointVector, usize, f64, f64) {
    let mut q = seed;
    clamp_to_limits(&mut q);
    let lambda2 = opts.damping * opts.damping;
    let mut last = (f64::INFINITY, f64::INFINITY);
    for iter in 0..opts.max_iters {
        let err = pose_error(target, &tcp_pose(&q));
        let pe = err.fixed_rows::<3>(0).norm();
        let re = err.fixed_rows::<3>(3).norm();
        last = (pe, re);
        if pe < opts.pos_tol && re < opts.rot_tol {
            return (q, iter, pe, re);
        }
        let j = jacobian(&q);
        let jjt: Matrix6<f64> = j * j.transpose() + Matrix6::identity() * lambda2;
        let Some(inv) = jjt.try_inverse() else { break };
        let dq = j.transpose() * (inv * err);
        let largest = dq.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let scale = if largest > opts.max_step { opts.max_step / largest } else { 1.0 };
        for i in 0..ARM_DOF {
            q[i] += dq[i] * scale;
        }
        clamp_to_limits(&mut q);
    }
    (q, opts.max_iters, last.0, last.1)
}

/// A small deterministic generator (xorshift64*) for restart seeds.
struct Rng(u64);
impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Solves for a configuration placing the TCP at `target`, starting from `seed` and then
/// from random configurations within the limits.
pub fn solve_ik(
    target: &Isometry3<f64>,
    seed: &JointVector,
    opts: &IkOptions,
) -> Result<IkSolution, IkError> {
    let mut rng = Rng(opts.seed | 1);
    let mut best = (f64::INFINITY, f64::INFINITY);
    let mut start = *seed;
    for attempt in 0..=opts.restarts {
        let (q, iterations, pos_error, rot_error) = solve_from(target, start, opts);
        if pos_error < opts.pos_tol && rot_error < opts.rot_tol {
            return Ok(IkSolution { q, iterations, pos_error, rot_error });
        }
        if pos_error + rot_error < best.0 + best.1 {
            best = (pos_error, rot_error);
        }
        let _ = attempt;
        for i in 0..ARM_DOF {
            // Restarts stay near the seed first, then spread over the whole range.
            let u = rng.next_f64();
            start[i] = Q_MIN[i] + u * (Q_MAX[i] - Q_MIN[i]);
        }
    }
    Err(IkError { attempts: opts.restarts + 1, pos_error: best.0, rot_error: best.1 })
}

/// The hand-down orientation with the fingers closing along world y, turned by `yaw` about
/// the world z axis (what the tabletop skills use).
pub fn top_down(yaw: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI)
}

/// A TCP orientation whose z axis (the approach and camera axis) points along `dir`, with
/// the hand's x axis as close to world `-z` as it can be (fingers close horizontally).
pub fn looking(dir: &Vector3<f64>) -> UnitQuaternion<f64> {
    let z = dir.normalize();
    let hint = if z.z.abs() > 0.95 { Vector3::x() } else { -Vector3::z() };
    let y = z.cross(&hint).normalize();
    let x = y.cross(&z);
    UnitQuaternion::from_matrix(&nalgebra::Matrix3::from_columns(&[x, y, z]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ready_pose_points_the_hand_down() {
        let t = tcp_pose(&Q_READY);
        let z = t.rotation * Vector3::z();
        assert!((z - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-6, "tcp z = {z}");
        // Franka's ready pose puts the end effector (the TCP) at x = 0.3069, z = 0.4867.
        let p = t.translation.vector;
        assert!(
            (p.x - 0.3069).abs() < 1e-3 && p.y.abs() < 1e-6 && (p.z - 0.4867).abs() < 1e-3,
            "tcp {p}"
        );
        let h = hand_pose(&Q_READY).translation.vector;
        assert!((h.z - (0.4867 + TCP_OFFSET)).abs() < 1e-3, "hand {h}");
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let q = [0.1, -0.5, 0.3, -2.0, 0.2, 1.6, 0.5];
        let j = jacobian(&q);
        let h = 1e-6;
        for i in 0..ARM_DOF {
            let mut qp = q;
            qp[i] += h;
            let dp = (tcp_pose(&qp).translation.vector - tcp_pose(&q).translation.vector) / h;
            let col = j.fixed_view::<3, 1>(0, i);
            assert!((dp - col).norm() < 1e-4, "joint {i}: {dp} vs {col}");
        }
    }

    #[test]
    fn ik_reaches_a_table_pose_within_limits() {
        let target = Isometry3::from_parts(Translation3::new(0.5, -0.25, 0.1), top_down(0.0));
        let sol = solve_ik(&target, &Q_READY, &IkOptions::default());
        let sol = match sol {
            Ok(s) => s,
            Err(e) => panic!("{e}"),
        };
        let reached = tcp_pose(&sol.q);
        assert!((reached.translation.vector - target.translation.vector).norm() < 1e-3);
        for i in 0..ARM_DOF {
            assert!(sol.q[i] >= Q_MIN[i] && sol.q[i] <= Q_MAX[i]);
        }
    }

    #[test]
    fn ik_reports_unreachable_targets() {
        let target = Isometry3::from_parts(Translation3::new(2.0, 0.0, 0.3), top_down(0.0));
        let opts = IkOptions { restarts: 2, ..IkOptions::default() };
        assert!(solve_ik(&target, &Q_READY, &opts).is_err());
    }
}
