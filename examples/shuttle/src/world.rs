//! The simulated warehouse: one aisle with a carriage on its rail, a mast and a fork,
//! shelf slots holding totes, and the faults a run may meet. Synchronous and
//! deterministic: the actions step it on the runtime's clock, one [`TICK`] at a time,
//! so a mission on the paused clock takes the time of its computations only.

use std::collections::BTreeMap;

/// The period at which the actions step the hardware, s.
pub const TICK: f64 = 0.1;
/// Cruise and walking speeds of the carriage, m/s.
pub const CRUISE: f64 = 1.0;
pub const WALKING: f64 = 0.25;
/// How fast the mast moves, m/s.
pub const MAST_SPEED: f64 = 0.5;

/// `x` to the millimetre: what the encoders resolve (and what the timeline prints).
fn to_mm(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0
}

/// A shelf slot: where it is along the aisle and at which height its tote sits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slot {
    pub position: f64,
    pub height: f64,
}

/// What can go wrong, scheduled by the scenario.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Faults {
    /// A light obstacle (a dropped carton) stands at this position of the aisle: the
    /// carriage at cruise speed stops in front of it; at walking pace it pushes it
    /// aside.
    pub obstacle_at: Option<f64>,
    /// The mast jams above this height.
    pub mast_jams_above: Option<f64>,
    /// The carriage's motor controller stops answering when the carriage passes this
    /// position, once (a driver that hangs: nothing fails, nothing moves).
    pub controller_hangs_at: Option<f64>,
}

/// The hardware's state.
#[derive(Clone, Debug)]
pub struct Warehouse {
    pub carriage: f64,
    pub mast: f64,
    /// The tote on the fork, if any, by the slot it came from.
    pub on_fork: Option<String>,
    /// Totes on the shelves and at the dock, by slot name.
    pub totes: BTreeMap<String, Slot>,
    pub delivered: Vec<String>,
    /// Where the dock is along the aisle.
    pub dock: f64,
    pub faults: Faults,
}

/// Where a step of the carriage left it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Drive {
    Moving(f64),
    Arrived(f64),
    Blocked(f64),
    /// The controller stopped answering: this step and every one after it until the
    /// driver is restarted (a new call) do nothing.
    Hung(f64),
}

/// Where a step of the mast left it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mast {
    Moving(f64),
    Arrived(f64),
    Jammed(f64),
}

impl Warehouse {
    pub fn new(totes: impl IntoIterator<Item = (String, Slot)>, dock: f64, faults: Faults) -> Self {
        Warehouse {
            carriage: 0.0,
            mast: 0.0,
            on_fork: None,
            totes: totes.into_iter().collect(),
            delivered: Vec::new(),
            dock,
            faults,
        }
    }

    /// One tick of the carriage towards `to` at `speed`.
    pub fn drive(&mut self, to: f64, speed: f64) -> Drive {
        let step = speed * TICK;
        let next = if (to - self.carriage).abs() <= step {
            to
        } else {
            to_mm(self.carriage + step * (to - self.carriage).signum())
        };
        if let Some(at) = self.faults.obstacle_at {
            let crosses = (self.carriage - at) * (next - at) <= 0.0 && self.carriage != at;
            if crosses && speed > WALKING {
                // Stops 30 cm short of it.
                self.carriage = to_mm(at - 0.3 * (to - self.carriage).signum());
                return Drive::Blocked(self.carriage);
            }
            if crosses {
                // Pushed aside at walking pace.
                self.faults.obstacle_at = None;
            }
        }
        if let Some(at) = self.faults.controller_hangs_at
            && (self.carriage - at) * (next - at) <= 0.0
        {
            self.faults.controller_hangs_at = None;
            self.carriage = next;
            return Drive::Hung(next);
        }
        self.carriage = next;
        if next == to {
            Drive::Arrived(next)
        } else {
            Drive::Moving(next)
        }
    }

    /// One tick of the mast towards `to`.
    pub fn lift(&mut self, to: f64) -> Mast {
        let step = MAST_SPEED * TICK;
        let next = if (to - self.mast).abs() <= step {
            to
        } else {
            to_mm(self.mast + step * (to - self.mast).signum())
        };
        if let Some(limit) = self.faults.mast_jams_above
            && next > limit
        {
            self.mast = limit;
            return Mast::Jammed(limit);
        }
        self.mast = next;
        if next == to {
            Mast::Arrived(next)
        } else {
            Mast::Moving(next)
        }
    }

    /// The slot the fork faces, within 2 cm along the aisle and 1 cm in height.
    fn facing(&self) -> Option<String> {
        self.totes
            .iter()
            .find(|(_, s)| {
                (s.position - self.carriage).abs() < 0.02 && (s.height - self.mast).abs() < 0.01
            })
            .map(|(name, _)| name.clone())
    }

    /// Pulls the tote the fork faces onto the carriage; `false` when there is none.
    pub fn pull(&mut self) -> bool {
        if self.on_fork.is_some() {
            return false;
        }
        match self.facing() {
            Some(name) => {
                self.totes.remove(&name);
                self.on_fork = Some(name);
                true
            }
            None => false,
        }
    }

    /// Puts the tote down in front of the fork (the dock, or a slot).
    pub fn push(&mut self) -> bool {
        match self.on_fork.take() {
            Some(name) => {
                if (self.carriage - self.dock).abs() < 0.02 {
                    self.delivered.push(name);
                } else {
                    let slot = Slot {
                        position: self.carriage,
                        height: self.mast,
                    };
                    self.totes.insert(name, slot);
                }
                true
            }
            None => false,
        }
    }
}
