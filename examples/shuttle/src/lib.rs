//! A warehouse shuttle supervised by ROAR agents: the example of a robot written from
//! the user's side of `roarc` and `roar-runtime` alone.
//!
//! The robot: a carriage on the rail of one aisle, a mast on the carriage and a
//! telescopic fork on the mast. Its decisional layer is four agents (`specs/`): `rail`
//! (where the carriage stands), `lift` (the mast's height), `fork` (the tote it holds)
//! and `job` (a retrieval order: fetch the tote of a slot, bring it to the dock). Their
//! functional layer here drives a simulated warehouse ([`world`]) on the runtime's
//! clock, a [`TICK`] at a time; on a real shuttle the same actions would drive the
//! motor controllers.
//!
//! What the specs show, besides the nominal order: the domain's symmetry rule (the
//! job's `gap(rail::goal, rail::position)` is the rail's `gap(position, goal)`), a task pre
//! over another agent's variable (the fork picks only in front of the slot), a
//! negotiation (the fork needs the mast that the driving rail keeps stowed: the rail
//! switches to holding still with the mast up) and a recovery matched by `failure ==
//! rail::Obstacle` (on at walking pace), and a driver that hangs, caught by the rail's
//! stall limit because the drive says it is alive at every step (`ctx.alive()`), and
//! recovered by `failure == roar::timeout`.

pub mod mission;
pub mod world;

use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::Duration;

use world::{CRUISE, Drive, Mast, TICK, WALKING, Warehouse};

/// The agents generated from `specs/` by `build.rs`.
pub mod spec {
    include!(concat!(env!("OUT_DIR"), "/shuttle.rs"));
}

/// The robot the actions drive, shared by the agents' implementations as the real
/// shuttle's controllers share one machine.
#[derive(Clone)]
pub struct Shuttle {
    world: Arc<Mutex<Warehouse>>,
}

impl Shuttle {
    pub fn new(world: Warehouse) -> Self {
        Shuttle {
            world: Arc::new(Mutex::new(world)),
        }
    }

    /// The warehouse as it is now.
    pub fn world(&self) -> MutexGuard<'_, Warehouse> {
        self.world.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// The agents, over this shuttle.
    pub fn agents(&self) -> spec::Agents {
        spec::agents(spec::Implementations {
            domain: Aisle,
            rail: self.clone(),
            lift: self.clone(),
            fork: self.clone(),
        })
    }

    async fn tick() {
        tokio::time::sleep(Duration::from_secs_f64(TICK)).await;
    }

    /// Drives the carriage to `to`, publishing where it is at every tick and saying the
    /// drive is alive (so that a controller that hangs is cancelled at the rail's
    /// stall limit), then holds it there until the call is cancelled.
    async fn run_carriage(
        &self,
        ctx: &spec::RailContext,
        to: f64,
        speed: f64,
    ) -> Result<bool, spec::RailError> {
        loop {
            Self::tick().await;
            let step = self.world().drive(to, speed);
            let at = match step {
                Drive::Moving(at) | Drive::Arrived(at) | Drive::Blocked(at) | Drive::Hung(at) => at,
            };
            // A failed publication means the call is over (its recipe was released).
            let _ = ctx.set_position(at).await;
            match step {
                Drive::Moving(_) => ctx.alive(),
                // Holding still is not a loop that steps: nothing to watch.
                Drive::Arrived(_) => return std::future::pending().await,
                Drive::Blocked(_) => return Err(spec::RailError::Obstacle),
                // The driver hung: silent from now on, as a real one would be.
                Drive::Hung(_) => return std::future::pending().await,
            }
        }
    }
}

/// The aisle's geometry, the logic domain's one function.
pub struct Aisle;

impl spec::Domain for Aisle {
    fn gap(&self, a: f64, b: f64) -> f64 {
        (a - b).abs()
    }
}

impl spec::RailActions for Shuttle {
    async fn drive(&self, ctx: spec::RailContext, to: f64) -> Result<bool, spec::RailError> {
        self.run_carriage(&ctx, to, CRUISE).await
    }

    async fn creep(&self, ctx: spec::RailContext, to: f64) -> Result<bool, spec::RailError> {
        self.run_carriage(&ctx, to, WALKING).await
    }
}

impl spec::LiftActions for Shuttle {
    async fn servo(&self, ctx: spec::LiftContext, to: f64) -> Result<bool, spec::LiftError> {
        loop {
            Self::tick().await;
            let step = self.world().lift(to);
            let at = match step {
                Mast::Moving(at) | Mast::Arrived(at) | Mast::Jammed(at) => at,
            };
            let _ = ctx.set_height(at).await;
            match step {
                Mast::Moving(_) => {}
                Mast::Arrived(_) => return Ok(true),
                Mast::Jammed(_) => return Err(spec::LiftError::Jammed),
            }
        }
    }
}

impl spec::ForkActions for Shuttle {
    async fn pull_tote(&self, _ctx: spec::ForkContext) -> Result<bool, spec::ForkError> {
        // Out, grip, in: two seconds.
        tokio::time::sleep(Duration::from_secs(2)).await;
        if self.world().pull() {
            Ok(true)
        } else {
            Err(spec::ForkError::Missed)
        }
    }

    async fn push_tote(&self, _ctx: spec::ForkContext) -> Result<bool, spec::ForkError> {
        tokio::time::sleep(Duration::from_secs(2)).await;
        if self.world().push() {
            Ok(true)
        } else {
            Err(spec::ForkError::Missed)
        }
    }
}
