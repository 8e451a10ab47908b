//! Planning for an agent that keeps the constraints it holds for others: the
//! protected atoms of [`super::plan`] ("Protected atoms"). A module of its own because
//! it only chooses between the two searches, each of which keeps the atoms its way.

use super::Logic;
use super::facts::Facts;
use super::plan::{NoPlan, Plan, PlanOptions};
use super::regress;
use super::term::TermId;

impl Logic {
    /// [`Logic::plan`] for an agent that keeps the atoms of `protected` true (the
    /// constraints it holds for others): a shortest plan none of whose states makes
    /// one of them false, among those that hold now (one that does not hold is not
    /// kept, and protects nothing). See "Protected atoms" in [`super::plan`].
    pub fn plan_protecting(
        &self,
        facts: &Facts,
        goal: &[TermId],
        protected: &[TermId],
        options: &PlanOptions,
    ) -> Result<Plan, NoPlan> {
        let knowledge = self.knowledge(facts);
        let kept: Vec<TermId> = (protected.iter().copied())
            .filter(|&atom| knowledge.holds(atom).is_true())
            .collect();
        drop(knowledge);
        if kept.is_empty() {
            return self.plan(facts, goal, options);
        }
        if let Some(breaking) = regress::breaking_tasks(self, &kept) {
            let mut narrowed = options.clone();
            narrowed.excluded.extend(breaking);
            if let Some(answer) = regress::plan(self, facts, goal, &narrowed) {
                return answer;
            }
        }
        self.plan_forward_protecting(facts, goal, &kept, options)
    }
}
