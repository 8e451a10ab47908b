//! The mission's "active strategy": which recipe each agent runs now, read from the
//! runtime's decision events as the mission goes (the recorder's `RecipeChosen` and
//! `RecipeEnded`), so that the live line and the report say what the execution layer
//! really chose. Agents of other processes record elsewhere: for them a distributed
//! mission adds the recipes whose actions run on this robot now (the action link's
//! calls in flight, [`MissionOptions::recipes_elsewhere`](super::MissionOptions)).

use std::collections::BTreeMap;
use std::sync::Arc;

use roar_runtime::Recorder;
use roar_runtime::record::Event;

/// `(agent, recipe)` of the recipes running in other processes, as far as this one
/// knows.
pub type RecipesElsewhere = Arc<dyn Fn() -> Vec<(String, String)> + Send + Sync>;

/// Follows a recorder: the recipes each agent runs, oldest first.
pub struct ActiveRecipes {
    recorder: Recorder,
    /// The first record not read yet.
    next: u64,
    running: BTreeMap<String, Vec<(String, String)>>,
    elsewhere: Option<RecipesElsewhere>,
}

impl ActiveRecipes {
    pub fn new(recorder: Recorder, elsewhere: Option<RecipesElsewhere>) -> Self {
        ActiveRecipes {
            recorder,
            next: 0,
            running: BTreeMap::new(),
            elsewhere,
        }
    }

    /// Reads what was recorded since the last call.
    pub fn update(&mut self) {
        for r in self.recorder.records_since(self.next) {
            self.next = r.seq + 1;
            match r.event {
                Event::RecipeChosen { task, recipe, .. } => {
                    self.running
                        .entry(r.agent)
                        .or_default()
                        .push((task, recipe));
                }
                Event::RecipeEnded { task, recipe, .. } => {
                    if let Some(runs) = self.running.get_mut(&r.agent)
                        && let Some(i) = runs
                            .iter()
                            .position(|x| *x == (task.clone(), recipe.clone()))
                    {
                        runs.remove(i);
                    }
                }
                _ => {}
            }
        }
    }

    /// The recipes `agent` runs now, oldest first.
    pub fn of(&self, agent: &str) -> Vec<String> {
        let mut out: Vec<String> = (self.running.get(agent).into_iter().flatten())
            .map(|(_, recipe)| recipe.clone())
            .collect();
        if let Some(elsewhere) = &self.elsewhere {
            for (a, recipe) in elsewhere() {
                if a == agent && !out.contains(&recipe) {
                    out.push(recipe);
                }
            }
        }
        out
    }

    /// pos's navigation recipe and the map it runs on, e.g. `3DPath_reach_goal via
    /// 3DMap<-stereo`; empty before pos runs one.
    pub fn strategy(&self) -> String {
        // The leg (`specs/pos.roar`) runs under every strategy: it is none of them.
        let Some(navigation) = self.of("pos").into_iter().rfind(|r| r != "leg_to") else {
            return String::new();
        };
        let has = |agent: &str, recipe: &str| self.of(agent).iter().any(|r| r == recipe);
        let map = if has("3DMap", "merge_stereo") {
            "3DMap<-stereo"
        } else if has("2DMap", "segments_from_laser") {
            "2DMap<-laser2D"
        } else if has("2DMap", "segments_from_stereo") {
            "2DMap<-stereo"
        } else {
            "no map yet"
        };
        format!("{navigation} via {map}")
    }
}
