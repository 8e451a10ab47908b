//! The motion controller (`Control`) and the drive base it commands.
//!
//! Model. The controller holds one setpoint at a time: a velocity command from `Avoid`
//! (2D loop) or an arc from `3DPath` (3D loop). A velocity command is a heartbeat: it
//! expires after [`MotionController::command_timeout`] and the rover stops, so a
//! navigation loop that is paused or dead halts the robot instead of letting it drive
//! blind. An arc is followed until its length has been driven, then the rover stops.
//! The drive base then applies the physical limits: the zone's top speed (scaling the
//! turn rate with it, so arcs keep their curvature) and acceleration limits.
//!
//! Why it is good enough: the supervision layer sees what a real controller shows it:
//! a setpoint it owns (`control::tracker` in the paper's Listing 2), a rover that stops
//! when the setpoint goes stale, and arcs that end. Tracking errors, wheel slip and
//! motor dynamics beyond acceleration limits are left out.

use super::geometry::{MotionArc, VelocityCommand};
use super::world::{RoverLimits, Zone};
use serde::{Deserialize, Serialize};
use std::fmt;

/// What the controller is doing.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case")]
pub enum ControlMode {
    Idle,
    Velocity {
        command: VelocityCommand,
        issued_at: f64,
    },
    Arc {
        arc: MotionArc,
        travelled: f64,
    },
}

/// A setpoint the controller refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControlError {
    /// A speed, turn rate, curvature or length was not a finite number (or the length
    /// was negative).
    InvalidSetpoint,
}

impl fmt::Display for ControlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ControlError::InvalidSetpoint => write!(f, "invalid motion setpoint"),
        }
    }
}

impl std::error::Error for ControlError {}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MotionController {
    mode: ControlMode,
    /// Seconds after which a velocity command that has not been renewed is dropped.
    pub command_timeout: f64,
}

impl Default for MotionController {
    fn default() -> Self {
        Self {
            mode: ControlMode::Idle,
            command_timeout: 0.5,
        }
    }
}

impl MotionController {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn mode(&self) -> ControlMode {
        self.mode
    }

    pub fn is_idle(&self) -> bool {
        self.mode == ControlMode::Idle
    }

    pub fn set_velocity(&mut self, command: VelocityCommand, now: f64) -> Result<(), ControlError> {
        if !command.is_finite() {
            return Err(ControlError::InvalidSetpoint);
        }
        self.mode = ControlMode::Velocity {
            command,
            issued_at: now,
        };
        Ok(())
    }

    pub fn follow_arc(&mut self, arc: MotionArc) -> Result<(), ControlError> {
        let finite = arc.speed.is_finite() && arc.curvature.is_finite() && arc.length.is_finite();
        if !finite || arc.length < 0.0 {
            return Err(ControlError::InvalidSetpoint);
        }
        self.mode = ControlMode::Arc {
            arc,
            travelled: 0.0,
        };
        Ok(())
    }

    pub fn stop(&mut self) {
        self.mode = ControlMode::Idle;
    }

    /// The command to send to the drive base at `now`; a stale velocity command is
    /// dropped here (the watchdog).
    pub fn setpoint(&mut self, now: f64) -> VelocityCommand {
        match self.mode {
            ControlMode::Idle => VelocityCommand::STOP,
            ControlMode::Velocity { command, issued_at } => {
                if now - issued_at > self.command_timeout {
                    self.mode = ControlMode::Idle;
                    VelocityCommand::STOP
                } else {
                    command
                }
            }
            ControlMode::Arc { arc, .. } => VelocityCommand::new(arc.speed, arc.turn_rate()),
        }
    }

    /// Accounts for `distance` driven; returns true when this completes the current arc.
    pub fn advance(&mut self, distance: f64) -> bool {
        if let ControlMode::Arc { arc, travelled } = &mut self.mode {
            *travelled += distance.abs();
            if *travelled >= arc.length {
                self.mode = ControlMode::Idle;
                return true;
            }
        }
        false
    }
}

/// The velocity the drive base achieves after `dt` seconds at `current`, asked for
/// `wanted`, on `zone`: speed limits first (speed and turn rate scaled together so the
/// curvature is kept), then acceleration limits.
pub fn drive(
    limits: &RoverLimits,
    zone: Zone,
    current: VelocityCommand,
    wanted: VelocityCommand,
    dt: f64,
) -> VelocityCommand {
    let wanted = if wanted.is_finite() {
        wanted
    } else {
        VelocityCommand::STOP
    };
    let v_cap = if wanted.v >= 0.0 {
        limits.max_speed(zone)
    } else {
        limits.max_reverse_speed
    };
    let mut scale: f64 = 1.0;
    if wanted.v.abs() > v_cap {
        scale = scale.min(v_cap / wanted.v.abs());
    }
    if wanted.w.abs() > limits.max_turn_rate {
        scale = scale.min(limits.max_turn_rate / wanted.w.abs());
    }
    let target = VelocityCommand::new(wanted.v * scale, wanted.w * scale);
    let step = |from: f64, to: f64, rate: f64| from + (to - from).clamp(-rate * dt, rate * dt);
    VelocityCommand::new(
        step(current.v, target.v, limits.max_accel),
        step(current.w, target.w, limits.max_turn_accel),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn velocity_commands_expire() {
        let mut c = MotionController::new();
        c.set_velocity(VelocityCommand::new(0.5, 0.1), 1.0)
            .expect("finite");
        assert_eq!(c.setpoint(1.4), VelocityCommand::new(0.5, 0.1));
        assert_eq!(c.setpoint(1.6), VelocityCommand::STOP);
        assert!(c.is_idle());
        assert_eq!(
            c.set_velocity(VelocityCommand::new(f64::NAN, 0.0), 2.0),
            Err(ControlError::InvalidSetpoint)
        );
    }

    #[test]
    fn arcs_end_after_their_length() {
        let mut c = MotionController::new();
        c.follow_arc(MotionArc {
            speed: 0.3,
            curvature: 0.5,
            length: 1.0,
        })
        .expect("valid");
        assert_eq!(c.setpoint(100.0), VelocityCommand::new(0.3, 0.15));
        assert!(!c.advance(0.6));
        assert!(c.advance(0.6));
        assert_eq!(c.setpoint(100.0), VelocityCommand::STOP);
        assert!(
            c.follow_arc(MotionArc {
                speed: 0.3,
                curvature: 0.5,
                length: -1.0
            })
            .is_err()
        );
    }

    #[test]
    fn drive_keeps_curvature_under_the_rough_speed_limit_and_ramps() {
        let limits = RoverLimits::default();
        let wanted = VelocityCommand::new(1.0, 0.5);
        let mut v = VelocityCommand::STOP;
        for _ in 0..30 {
            v = drive(&limits, Zone::Rough, v, wanted, 0.1);
        }
        assert!((v.v - limits.max_speed_rough).abs() < 1e-12);
        assert!((v.w / v.v - 0.5).abs() < 1e-12);
        let first = drive(&limits, Zone::Flat, VelocityCommand::STOP, wanted, 0.1);
        assert!((first.v - 0.1).abs() < 1e-12, "acceleration limited");
    }
}
