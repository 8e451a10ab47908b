//! The vectors of closures, recycled per thread (see [`Buffers`]).

use std::cell::RefCell;

use super::{Args, Bound, Closure, Lit, NodeId, NodeKey, NodeState, OpKey, Rel};
use crate::term::{Symbol, TermId, Value};

/// The vectors of a closure, recycled: a closure gives them back when it is dropped,
/// and the next one built on the same thread takes them. Planning builds a closure per
/// state and drops it microseconds later; a dozen fresh vectors each time cost as much
/// as the reasoning over a few facts.
#[derive(Clone, Debug, Default)]
pub(super) struct Buffers {
    pub(super) nodes: Vec<NodeKey>,
    pub(super) loose: Vec<(Symbol, Value)>,
    pub(super) ops: Vec<NodeId>,
    pub(super) term_nodes: Vec<(TermId, NodeId)>,
    pub(super) state: Vec<NodeState>,
    pub(super) lits: Vec<Lit>,
    pub(super) lit_seen: Vec<((Rel, NodeId, NodeId), ())>,
    pub(super) sig: Vec<((OpKey, Args), NodeId)>,
    pub(super) bounds: Vec<(Option<Bound>, Option<Bound>)>,
    pub(super) succ: Vec<Vec<(NodeId, bool)>>,
    pub(super) diseqs: Vec<(NodeId, NodeId)>,
    pub(super) edges: Vec<(NodeId, NodeId, bool)>,
    pub(super) mentioned: Vec<Symbol>,
}

impl Buffers {
    /// Sets of buffers a thread keeps.
    const POOLED: usize = 8;
    /// Elements beyond which a vector is freed rather than kept.
    const KEPT: usize = 1024;

    /// A set of buffers, boxed: the closure moves the vectors out and keeps the box,
    /// so that nothing larger than a pointer is copied on the way in or back.
    pub(super) fn take() -> Box<Buffers> {
        BUFFERS
            .try_with(|pool| pool.try_borrow_mut().ok().and_then(|mut pool| pool.pop()))
            .ok()
            .flatten()
            .unwrap_or_default()
    }

    fn give_back(mut self: Box<Self>) {
        let large = [
            self.nodes.capacity(),
            self.state.capacity(),
            self.lits.capacity(),
            self.loose.capacity(),
            self.succ.len(),
        ];
        if large.iter().any(|&capacity| capacity > Self::KEPT) {
            return;
        }
        self.nodes.clear();
        self.loose.clear();
        self.ops.clear();
        self.term_nodes.clear();
        self.state.clear();
        self.lits.clear();
        self.lit_seen.clear();
        self.sig.clear();
        self.bounds.clear();
        self.succ.iter_mut().for_each(Vec::clear);
        self.diseqs.clear();
        self.edges.clear();
        self.mentioned.clear();
        // A closure dropped while the thread's storage is torn down frees its buffers.
        let _ = BUFFERS.try_with(|pool| {
            if let Ok(mut pool) = pool.try_borrow_mut()
                && pool.len() < Self::POOLED
            {
                pool.push(self);
            }
        });
    }
}

thread_local! {
    // Boxed on purpose: a set moves in and out of a closure as one pointer.
    #[allow(clippy::vec_box)]
    static BUFFERS: RefCell<Vec<Box<Buffers>>> = const { RefCell::new(Vec::new()) };
}

impl Drop for Closure<'_> {
    fn drop(&mut self) {
        let Some(mut shell) = self.recycled.take() else {
            return;
        };
        shell.nodes = std::mem::take(&mut self.nodes);
        shell.loose = std::mem::take(&mut self.loose);
        shell.ops = std::mem::take(&mut self.ops);
        shell.term_nodes = self.term_nodes.take_vec();
        shell.state = std::mem::take(&mut self.state);
        shell.lits = std::mem::take(&mut self.lits);
        shell.lit_seen = self.lit_seen.take_vec();
        shell.sig = self.sig.take_vec();
        shell.bounds = std::mem::take(&mut self.bounds);
        shell.succ = std::mem::take(&mut self.succ);
        shell.diseqs = std::mem::take(&mut self.diseqs);
        shell.edges = std::mem::take(&mut self.edges);
        shell.mentioned = std::mem::take(&mut self.mentioned);
        shell.give_back();
    }
}
