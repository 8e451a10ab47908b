//! Pass 4: what needs every item of an agent checked first. Recipes are matched to
//! their tasks (E0504, W0002), recipe-call cycles found (E0509), the warnings of unused
//! private variables (W0001) and unselectable recipes (W0003) given, and the model
//! assembled when no error was reported.
//!
//! Matching is by lookup: each task's post-conditions are indexed by
//! [`Expr::fingerprint`], so a recipe only looks at the tasks that share one of its
//! `Post` conditions, and [`Expr::same_as`] confirms.

use rustc_hash::FxHashMap;

use crate::diagnostics::{Code, Diagnostic};
use crate::model::{self, AgentId, Expr, RecipeId, TaskId, VarKind};

use super::analysis::{self, Edge};
use super::body::CheckedRecipe;
use super::{AgentInfo, Checker};

/// Post-conditions indexed by [`Expr::fingerprint`]: fingerprint to positions.
type PostIndex<T> = FxHashMap<u64, Vec<T>>;

/// How many of a task's post-conditions (with their fingerprints) a recipe's `Post`
/// holds.
fn matched_posts(
    task: &[Expr],
    prints: &[u64],
    post_index: &PostIndex<usize>,
    post: &[Expr],
) -> usize {
    task.iter()
        .zip(prints)
        .filter(|(q, print)| {
            post_index
                .get(print)
                .is_some_and(|ps| ps.iter().any(|&p| post[p].same_as(q)))
        })
        .count()
}

/// The tasks a recipe implements by its `Post`, in declaration order; otherwise the
/// task that comes closest (most of its post matched), for the hint. `task_prints`
/// holds the fingerprints of each task's post-conditions, computed once per agent.
fn implemented_tasks(
    info: &AgentInfo<'_>,
    task_index: &PostIndex<TaskId>,
    task_prints: &[Vec<u64>],
    post: &[Expr],
) -> Result<Vec<TaskId>, Option<TaskId>> {
    let prints: Vec<u64> = post.iter().map(Expr::fingerprint).collect();
    let mut post_index: PostIndex<usize> = FxHashMap::default();
    for (i, &print) in prints.iter().enumerate() {
        post_index.entry(print).or_default().push(i);
    }
    let mut candidates: Vec<TaskId> = prints
        .iter()
        .filter_map(|print| task_index.get(print))
        .flatten()
        .copied()
        .collect();
    candidates.sort_unstable();
    candidates.dedup();
    let mut implemented = Vec::new();
    let mut closest: Option<(usize, TaskId)> = None;
    for task in candidates {
        let posts = &info.model.tasks[task.index()].post;
        let matched = matched_posts(posts, &task_prints[task.index()], &post_index, post);
        if matched == posts.len() {
            implemented.push(task);
        } else if matched > 0 && closest.is_none_or(|(best, _)| matched > best) {
            closest = Some((matched, task));
        }
    }
    if implemented.is_empty() {
        Err(closest.map(|(_, t)| t))
    } else {
        Ok(implemented)
    }
}

impl<'a> Checker<'a> {
    pub(super) fn finish(&mut self) -> Option<model::Model> {
        let mut recipe_tasks: Vec<Vec<Vec<TaskId>>> = Vec::with_capacity(self.agents.len());
        for index in 0..self.agents.len() {
            let agent = AgentId::from_index(index);
            recipe_tasks.push(self.match_recipes(agent));
            self.recipe_cycles(agent);
            self.unselectable_recipes(agent);
            self.unused_vars(agent);
        }
        if self.diags.iter().any(Diagnostic::is_error) {
            return None;
        }
        let mut agents = Vec::with_capacity(self.agents.len());
        for (info, tasks) in self.agents.iter_mut().zip(recipe_tasks) {
            let checked: Vec<CheckedRecipe> = info.recipes.drain(..).flatten().collect();
            let calls: Vec<Vec<Edge>> = checked.iter().map(|r| r.calls.clone()).collect();
            let direct: Vec<Vec<AgentId>> = checked.iter().map(|r| r.constrains.clone()).collect();
            let constrains = transitive_constrains(direct, &calls);
            let mut model = std::mem::take(&mut info.model);
            model.recipes = checked
                .into_iter()
                .zip(tasks)
                .zip(constrains)
                .zip(&info.recipe_decls)
                .map(|(((r, tasks), constrains), decl)| model::Recipe {
                    name: decl.name.name.clone(),
                    span: decl.name.span,
                    tasks,
                    explicit_task: r.explicit_task.is_some(),
                    pre: r.pre,
                    post: r.post,
                    prefer: decl.prefer.as_ref().map_or(0, |p| p.value),
                    body: r.body,
                    end: r.end,
                    locals: r.locals,
                    params: r.params,
                    constrains,
                })
                .collect();
            agents.push(model);
        }
        Some(model::Model {
            types: std::mem::take(&mut self.types),
            functions: std::mem::take(&mut self.functions),
            rules: std::mem::take(&mut self.rules),
            agents,
        })
    }

    /// The tasks of each recipe (E0504 when none), and W0002 for tasks without one.
    fn match_recipes(&mut self, agent: AgentId) -> Vec<Vec<TaskId>> {
        let info = &self.agents[agent.index()];
        let task_prints: Vec<Vec<u64>> = info
            .model
            .tasks
            .iter()
            .map(|task| task.post.iter().map(Expr::fingerprint).collect())
            .collect();
        let mut task_index: PostIndex<TaskId> = FxHashMap::default();
        for (i, prints) in task_prints.iter().enumerate() {
            for &print in prints {
                let ids = task_index.entry(print).or_default();
                if ids.last() != Some(&TaskId::from_index(i)) {
                    ids.push(TaskId::from_index(i));
                }
            }
        }
        // With a task whose post did not type, a miss may be that task's fault; with a
        // recipe whose `Post` did not type, a task without recipe may be that recipe's.
        let all_posts_typed = info.task_post_complete.iter().all(|&c| c);
        let all_recipe_posts_typed = info
            .recipes
            .iter()
            .flatten()
            .all(|r| r.post_complete || r.explicit_task.is_some());
        let mut has_recipe = vec![false; info.model.tasks.len()];
        let mut result = Vec::with_capacity(info.recipes.len());
        let mut reports = Vec::new();
        for (r, checked) in info.recipes.iter().enumerate() {
            let Some(checked) = checked else {
                result.push(Vec::new());
                continue;
            };
            let tasks = match checked.explicit_task {
                Some(Some(task)) => vec![task],
                Some(None) => Vec::new(),
                None if !checked.post_complete || !all_posts_typed => Vec::new(),
                None => match implemented_tasks(info, &task_index, &task_prints, &checked.post) {
                    Ok(tasks) => tasks,
                    Err(closest) => {
                        let recipe = RecipeId::from_index(r);
                        reports.push(self.no_task(info, recipe, &checked.post, closest));
                        Vec::new()
                    }
                },
            };
            for t in &tasks {
                has_recipe[t.index()] = true;
            }
            result.push(tasks);
        }
        for (t, task) in info.model.tasks.iter().enumerate() {
            if !has_recipe[t] && info.task_post_complete[t] && all_recipe_posts_typed {
                reports.push(
                    Diagnostic::new(
                        Code::TaskWithoutRecipe,
                        format!("the task `{}` has no recipe", task.name),
                        task.span,
                        "no recipe implements it",
                    )
                    .with_hint(
                        "it can only be satisfied by assigning controllable variables; add a recipe whose `Post` holds its post-conditions",
                    ),
                );
            }
        }
        for d in reports {
            self.report(d);
        }
        result
    }

    fn no_task(
        &self,
        info: &AgentInfo<'_>,
        recipe: RecipeId,
        post: &[Expr],
        closest: Option<TaskId>,
    ) -> Diagnostic {
        let decl = info.recipe_decls[recipe.index()];
        let d = Diagnostic::new(
            Code::RecipeWithoutTask,
            format!("the recipe `{}` implements no task", decl.name.name),
            decl.name.span,
            "no task has all its post-conditions in this recipe's `Post`",
        );
        match closest {
            Some(task) => {
                let task = &info.model.tasks[task.index()];
                let missing = task
                    .post
                    .iter()
                    .filter(|q| !post.iter().any(|p| p.same_as(q)));
                let d = missing.fold(d, |d, q| {
                    d.with_secondary(q.span, "not among the recipe's `Post`")
                });
                d.with_secondary(task.span, "the closest task")
                    .with_hint(format!(
                        "add the missing post-conditions of `{0}` to `Post`, or write `task = {0}`",
                        task.name
                    ))
            }
            None => d.with_hint(
                "a recipe implements the tasks whose post-conditions all appear in its `Post`; or name one with `task = name`",
            ),
        }
    }

    /// E0509: every call that closes a cycle of recipe calls.
    fn recipe_cycles(&mut self, agent: AgentId) {
        let info = &self.agents[agent.index()];
        let calls: Vec<Vec<Edge>> = info
            .recipes
            .iter()
            .map(|r| r.as_ref().map_or_else(Vec::new, |r| r.calls.clone()))
            .collect();
        let mut reports = Vec::new();
        for (from, edge) in analysis::back_edges(&calls) {
            let caller = &info.recipe_decls[from].name;
            let callee = &info.recipe_decls[edge.target].name;
            let message = if from == edge.target {
                format!("the recipe `{}` calls itself", caller.name)
            } else {
                format!(
                    "the recipe `{}` calls `{}`, which calls it back",
                    caller.name, callee.name
                )
            };
            reports.push(
                Diagnostic::new(
                    Code::RecursiveRecipe,
                    message,
                    edge.span,
                    "this call closes a cycle",
                )
                .with_secondary(callee.span, format!("`{}` declared here", callee.name))
                .with_hint("a recipe call runs inline: a cycle of them would never end"),
            );
        }
        for d in reports {
            self.report(d);
        }
    }

    /// W0003: a `Pre` condition that is always false, `failure` tests that exclude each
    /// other, or one variable pinned to two values.
    fn unselectable_recipes(&mut self, agent: AgentId) {
        let info = &self.agents[agent.index()];
        let mut reports = Vec::new();
        for (r, checked) in info.recipes.iter().enumerate() {
            let Some(checked) = checked else { continue };
            let name = &info.recipe_decls[r].name.name;
            if let Some(cond) = checked.pre.iter().find(|c| analysis::always_false(c)) {
                reports.push(
                    Diagnostic::new(
                        Code::UnselectableRecipe,
                        format!("the recipe `{name}` can never be selected"),
                        cond.span,
                        "this condition is always false",
                    )
                    .with_hint("remove the recipe, or fix its `Pre`"),
                );
                continue;
            }
            let tests: Vec<(usize, analysis::FailureTest)> = checked
                .pre
                .iter()
                .enumerate()
                .filter_map(|(i, c)| analysis::failure_test(c).map(|t| (i, t)))
                .collect();
            if let Some((first, second)) = analysis::contradictory_failure_tests(&tests) {
                reports.push(
                    Diagnostic::new(
                        Code::UnselectableRecipe,
                        format!("the recipe `{name}` can never be selected"),
                        checked.pre[second].span,
                        "this test excludes the other",
                    )
                    .with_secondary(checked.pre[first].span, "this test")
                    .with_hint("the `failure` tests of a `Pre` must all hold at once"),
                );
            } else if let Some((first, second)) = analysis::contradictory_pins(&checked.pre) {
                reports.push(
                    Diagnostic::new(
                        Code::UnselectableRecipe,
                        format!("the recipe `{name}` can never be selected"),
                        checked.pre[second].span,
                        "this condition excludes the other",
                    )
                    .with_secondary(checked.pre[first].span, "this condition")
                    .with_hint("the conditions of a `Pre` must all hold at once"),
                );
            }
        }
        for d in reports {
            self.report(d);
        }
    }

    /// W0001 for private variables nothing reads. Controllable and readable variables
    /// are the agent's interface: other agents and the mission read them, so they are
    /// never reported.
    fn unused_vars(&mut self, agent: AgentId) {
        let info = &self.agents[agent.index()];
        let mut reports = Vec::new();
        for (var, read) in info.model.vars.iter().zip(&info.var_read) {
            if var.kind == VarKind::Private && !read && !var.name.starts_with('_') {
                reports.push(
                    Diagnostic::new(
                        Code::UnusedVariable,
                        format!("the private variable `{}` is never read", var.name),
                        var.span,
                        "never read",
                    )
                    .with_hint(format!(
                        "remove it, or name it `_{}` if this is intended",
                        var.name
                    )),
                );
            }
        }
        for d in reports {
            self.report(d);
        }
    }
}

/// Each recipe's constrained agents, with those of the recipes it calls (which run
/// inline). Post-order over the call graph, iteratively; an edge back into the current
/// path (a cycle, already reported) is skipped.
fn transitive_constrains(mut sets: Vec<Vec<AgentId>>, calls: &[Vec<Edge>]) -> Vec<Vec<AgentId>> {
    #[derive(Clone, Copy, PartialEq)]
    enum Mark {
        New,
        OnPath,
        Done,
    }
    let mut mark = vec![Mark::New; calls.len()];
    for root in 0..calls.len() {
        if mark[root] != Mark::New {
            continue;
        }
        mark[root] = Mark::OnPath;
        let mut path = vec![(root, 0usize)];
        while let Some(&mut (node, ref mut next)) = path.last_mut() {
            if let Some(edge) = calls[node].get(*next) {
                *next += 1;
                if mark[edge.target] == Mark::New {
                    mark[edge.target] = Mark::OnPath;
                    path.push((edge.target, 0));
                }
                continue;
            }
            let mut merged = std::mem::take(&mut sets[node]);
            for edge in &calls[node] {
                if mark[edge.target] == Mark::Done {
                    merged.extend_from_slice(&sets[edge.target]);
                }
            }
            merged.sort_unstable();
            merged.dedup();
            sets[node] = merged;
            mark[node] = Mark::Done;
            path.pop();
        }
    }
    sets
}
