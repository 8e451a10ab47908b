//! The forward search of [`super`]: breadth first over states, trying only the steps
//! reached from the goal (the parent module's doc, "Forward search"). Apart from the
//! plan's types and the semantics of a step, which both searches and replay share.

use super::super::Logic;
use super::super::closure::{Closure, FxMap, Inputs};
use super::super::facts::{Facts, StateKey};
use super::super::query::{explain, holds_in};
use super::super::term::{Symbol, TermId};
use super::{NoPlan, NoPlanReason, Plan, PlanOptions, Search, Step, TaskId};

/// Whether every protected atom holds on a state.
fn keeps(logic: &Logic, facts: &Facts, closure: &Closure<'_>, protected: &[TermId]) -> bool {
    (protected.iter()).all(|&atom| holds_in(logic, facts, closure, atom).is_true())
}

struct SearchNode {
    facts: Facts,
    parent: usize,
    step: Option<Step>,
}

impl Logic {
    /// The forward search alone, whatever the query: what the fragment does not cover,
    /// and the reference regression is tested against.
    pub fn plan_forward_only(
        &self,
        facts: &Facts,
        goal: &[TermId],
        options: &PlanOptions,
    ) -> Result<Plan, NoPlan> {
        self.plan_forward_protecting(facts, goal, &[], options)
    }

    /// The forward search, every state of the plan keeping `protected` true.
    pub fn plan_forward_protecting(
        &self,
        facts: &Facts,
        goal: &[TermId],
        protected: &[TermId],
        options: &PlanOptions,
    ) -> Result<Plan, NoPlan> {
        let root = Closure::build(
            self,
            &Inputs {
                facts,
                keep: None,
                extra: &[],
            },
        );
        self.plan_forward(facts, &root, goal, protected, options)
    }

    /// `protected`: atoms every state of the plan keeps true (none, but for
    /// [`Logic::plan_protecting`]).
    pub(super) fn plan_forward<'l>(
        &'l self,
        facts: &Facts,
        root: &Closure<'l>,
        goal: &[TermId],
        protected: &[TermId],
        options: &PlanOptions,
    ) -> Result<Plan, NoPlan> {
        if root.conflict.is_some() {
            let conflict = explain(self, facts, None);
            let reasons = vec![NoPlanReason::Inconsistent(conflict)];
            return Err(NoPlan { reasons, nodes: 0 });
        }
        let open: Vec<TermId> = goal
            .iter()
            .copied()
            .filter(|&atom| !holds_in(self, facts, root, atom).is_true())
            .collect();
        if open.is_empty() {
            return Ok(Plan {
                steps: Vec::new(),
                nodes: 0,
                search: Search::Forward,
            });
        }
        // The usual one-step plan: the breadth-first order tries the tasks whose post
        // contains a goal atom as written first, so they are tried before anything else
        // is built; the answer is the one the full search would give.
        let mut nodes = 0;
        if options.max_depth > 0 {
            match self.one_step(facts, root, goal, &open, protected, options) {
                Ok(plan) => return Ok(plan),
                Err(tried) => nodes = tried,
            }
        }
        let (mut steps, vars) = self.reached_from(facts, goal, goal, &options.excluded);
        // Producers of a goal atom first: the usual one-step plan is then found
        // before any other successor is built. The sort is stable: ids stay in order.
        steps.sort_by_key(|step| match step {
            Step::Task(id) => {
                let produces = self
                    .task(*id)
                    .is_some_and(|task| task.post.iter().any(|atom| goal.contains(atom)));
                u8::from(!produces)
            }
            Step::Assign { .. } => 2,
        });
        // A goal of one atom: its reach is the goal's, no need to walk it twice.
        let unproducible: Vec<TermId> = if steps.is_empty() {
            open.clone()
        } else if open.len() == 1 && goal.len() == 1 {
            Vec::new()
        } else {
            open.iter()
                .copied()
                .filter(|&atom| {
                    self.reached_from(facts, &[atom], goal, &options.excluded)
                        .0
                        .is_empty()
                })
                .collect()
        };
        if !unproducible.is_empty() {
            let text = unproducible
                .iter()
                .map(|&a| self.terms().display(a).to_string())
                .collect();
            let reason = NoPlanReason::Unproducible {
                atoms: unproducible,
                text,
            };
            return Err(NoPlan {
                reasons: vec![reason],
                nodes: 0,
            });
        }
        // Facts over variables nothing reached mentions cannot change nor matter:
        // states carry only the others, so their cost follows what is reached. A
        // protected atom may read such variables: its states keep every fact.
        let search = |facts: &Facts, root: &Closure<'l>| {
            self.breadth_first(facts, root, goal, &open, &steps, nodes, protected, options)
        };
        if !protected.is_empty() || facts.all_within(self.terms(), &vars) {
            return search(facts, root);
        }
        let relevant = facts.restricted_to(self.terms(), &vars);
        let root = Closure::build(
            self,
            &Inputs {
                facts: &relevant,
                keep: None,
                extra: &[],
            },
        );
        search(&relevant, &root)
    }

    /// A plan of one task whose post contains a goal atom as written (by id), or the
    /// nodes tried.
    fn one_step<'l>(
        &'l self,
        facts: &Facts,
        root: &Closure<'l>,
        goal: &[TermId],
        open: &[TermId],
        protected: &[TermId],
        options: &PlanOptions,
    ) -> Result<Plan, usize> {
        let mut producers: Vec<TaskId> = Vec::new();
        let mut vars = Vec::new();
        for &atom in goal {
            vars.clear();
            self.terms().collect_vars(atom, &mut vars);
            for &var in &vars {
                for &id in self.producers_of(var) {
                    let posts = self.task(id).is_some_and(|task| task.post.contains(&atom));
                    if posts && !options.excluded.contains(&id) {
                        producers.push(id);
                    }
                }
            }
        }
        producers.sort_unstable();
        producers.dedup();
        // A state of values only, without rules: after the task, the values it did not
        // touch cannot interact with its post (no atom links them, and every variable
        // the post mentions was forgotten), so the state is consistent exactly when the
        // post is on its own, and a goal atom the post asserts then holds.
        let values_only = self.rules().is_empty() && facts.atoms().is_empty();
        let mut nodes = 0;
        for id in producers {
            if nodes == options.max_nodes {
                break;
            }
            nodes += 1;
            let step = Step::Task(id);
            if self.applicable(root, facts, &step, open).is_err() {
                continue;
            }
            let posted = |atom: &TermId| self.task(id).is_some_and(|t| t.post.contains(atom));
            if values_only && protected.is_empty() && goal.iter().all(posted) {
                if !self.post_consistent(id) {
                    continue;
                }
                return Ok(Plan {
                    steps: vec![step],
                    nodes,
                    search: Search::Forward,
                });
            }
            let successor = self.next_state(facts, &step);
            let inputs = Inputs {
                facts: &successor,
                keep: None,
                extra: &[],
            };
            let after = Closure::build(self, &inputs);
            // An atom the task just asserted holds on a consistent state.
            let reached = after.conflict.is_none()
                && keeps(self, &successor, &after, protected)
                && goal.iter().all(|&atom| {
                    posted(&atom) || holds_in(self, &successor, &after, atom).is_true()
                });
            if reached {
                return Ok(Plan {
                    steps: vec![step],
                    nodes,
                    search: Search::Forward,
                });
            }
        }
        Err(nodes)
    }

    /// `open`: the goal atoms that do not hold on `facts`, so that a step whose post
    /// has one of them is known not to hold already; `nodes`: already tried.
    #[allow(clippy::too_many_arguments)]
    fn breadth_first<'l>(
        &'l self,
        facts: &Facts,
        root: &Closure<'l>,
        goal: &[TermId],
        open: &[TermId],
        steps: &[Step],
        nodes: usize,
        protected: &[TermId],
        options: &PlanOptions,
    ) -> Result<Plan, NoPlan> {
        // The root's facts are borrowed (node 0 holds none), and the states seen are
        // keyed only once a successor must be kept: a one-step plan copies no state.
        let mut arena = vec![SearchNode {
            facts: Facts::new(),
            parent: 0,
            step: None,
        }];
        let mut closures: Vec<Option<Closure<'l>>> = vec![None];
        let mut seen: FxMap<StateKey, ()> = FxMap::default();
        let mut frontier = vec![0usize];
        let mut nodes = nodes;
        for _depth in 0..options.max_depth {
            let mut next = Vec::new();
            for &index in &frontier {
                let owned;
                let closure = if index == 0 {
                    root
                } else {
                    let Some(closure) = closures[index].take() else {
                        continue;
                    };
                    owned = closure;
                    &owned
                };
                let mut born = Vec::new();
                for step in steps {
                    nodes += 1;
                    if nodes > options.max_nodes {
                        let reason = NoPlanReason::BudgetExhausted {
                            nodes: options.max_nodes,
                        };
                        return Err(NoPlan {
                            reasons: vec![reason],
                            nodes: nodes - 1,
                        });
                    }
                    let (state, known_false) = if index == 0 {
                        (facts, open)
                    } else {
                        (&arena[index].facts, &[][..])
                    };
                    let Ok(successor) = self.successor(closure, state, step, known_false) else {
                        continue;
                    };
                    let inputs = Inputs {
                        facts: &successor,
                        keep: None,
                        extra: &[],
                    };
                    let after = Closure::build(self, &inputs);
                    if after.conflict.is_some() || !keeps(self, &successor, &after, protected) {
                        continue;
                    }
                    if goal
                        .iter()
                        .all(|&atom| holds_in(self, &successor, &after, atom).is_true())
                    {
                        let mut steps = path_to(&arena, index);
                        steps.push(step.clone());
                        let search = Search::Forward;
                        return Ok(Plan {
                            steps,
                            nodes,
                            search,
                        });
                    }
                    if seen.is_empty() {
                        seen.insert(facts.state_key(), ());
                    }
                    if seen.insert(successor.state_key(), ()).is_none() {
                        born.push((successor, after, step.clone()));
                    }
                }
                for (successor, closure, step) in born {
                    arena.push(SearchNode {
                        facts: successor,
                        parent: index,
                        step: Some(step),
                    });
                    closures.push(Some(closure));
                    next.push(arena.len() - 1);
                }
            }
            if next.is_empty() {
                return Err(NoPlan {
                    reasons: vec![NoPlanReason::Exhausted],
                    nodes,
                });
            }
            frontier = next;
        }
        let reason = NoPlanReason::DepthBound {
            max_depth: options.max_depth,
        };
        Err(NoPlan {
            reasons: vec![reason],
            nodes,
        })
    }

    /// The steps reached from `goal` (see the module doc), tasks by id then
    /// assignments.
    pub fn reached_steps(&self, facts: &Facts, goal: &[TermId], excluded: &[TaskId]) -> Vec<Step> {
        self.reached_from(facts, goal, goal, excluded).0
    }

    /// The steps reached from the variables of `seeds`, assignments taking their
    /// candidate values from `goal` and the pres.
    fn reached_from(
        &self,
        facts: &Facts,
        seeds: &[TermId],
        goal: &[TermId],
        excluded: &[TaskId],
    ) -> (Vec<Step>, Vec<Symbol>) {
        let store = self.terms();
        // Sorted vectors: the sets are small and a binary search beats a tree.
        let mut vars: Vec<Symbol> = Vec::new();
        let mut work: Vec<Symbol> = Vec::new();
        for &atom in seeds {
            store.collect_vars(atom, &mut work);
        }
        let mut tasks: Vec<TaskId> = Vec::new();
        // The atoms that link variables (two or more of them), with their variables.
        let links: Vec<Vec<Symbol>> = facts
            .atoms()
            .iter()
            .map(|fact| store.vars_of(fact.atom))
            .filter(|vars| vars.len() > 1)
            .collect();
        while let Some(var) = work.pop() {
            let Err(at) = vars.binary_search(&var) else {
                continue;
            };
            vars.insert(at, var);
            for &id in self.producers_of(var) {
                if excluded.contains(&id) {
                    continue;
                }
                let Err(at) = tasks.binary_search(&id) else {
                    continue;
                };
                tasks.insert(at, id);
                if let Some(task) = self.task(id) {
                    work.extend_from_slice(&task.mentioned);
                }
            }
            for link in &links {
                if link.binary_search(&var).is_ok() {
                    work.extend_from_slice(link);
                }
            }
        }
        let mut steps: Vec<Step> = tasks.into_iter().map(Step::Task).collect();
        steps.extend(self.assignments(goal, |var| vars.binary_search(&var).is_ok()));
        (steps, vars)
    }
}

fn path_to(arena: &[SearchNode], mut index: usize) -> Vec<Step> {
    let mut steps = Vec::new();
    while index != 0 {
        let node = &arena[index];
        if let Some(step) = &node.step {
            steps.push(step.clone());
        }
        index = node.parent;
    }
    steps.reverse();
    steps
}
