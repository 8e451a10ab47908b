//! The closure's keys: a fast hasher for small integer keys, a map that stays a
//! vector while small, and a node's argument list stored inline up to three.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hash, Hasher};

use super::NodeId;

/// FxHash: the keys here are small integers and short vectors of them; SipHash's
/// resistance to collisions chosen by an attacker buys nothing inside one query.
#[derive(Default, Clone, Copy)]
pub(crate) struct FxHasher(u64);

impl Hasher for FxHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &byte in bytes {
            self.write_u64(u64::from(byte));
        }
    }

    fn write_u8(&mut self, i: u8) {
        self.write_u64(u64::from(i));
    }

    fn write_u32(&mut self, i: u32) {
        self.write_u64(u64::from(i));
    }

    fn write_usize(&mut self, i: usize) {
        self.write_u64(i as u64);
    }

    fn write_u64(&mut self, i: u64) {
        self.0 = (self.0.rotate_left(5) ^ i).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

pub(crate) type FxMap<K, V> = HashMap<K, V, BuildHasherDefault<FxHasher>>;

/// A map that stays a vector scanned linearly while it is small: most closures have
/// a dozen nodes, and hashing their keys (values, argument lists) costs more than
/// comparing them.
#[derive(Clone, Debug)]
pub(crate) struct SmallMap<K, V> {
    small: Vec<(K, V)>,
    large: Option<FxMap<K, V>>,
}

impl<K, V> Default for SmallMap<K, V> {
    fn default() -> Self {
        SmallMap {
            small: Vec::new(),
            large: None,
        }
    }
}

impl<K: Eq + Hash, V> SmallMap<K, V> {
    const LINEAR: usize = 24;

    pub(crate) fn get(&self, key: &K) -> Option<&V> {
        match &self.large {
            Some(map) => map.get(key),
            None => self.small.iter().find(|(k, _)| k == key).map(|(_, v)| v),
        }
    }

    pub(crate) fn contains_key(&self, key: &K) -> bool {
        self.get(key).is_some()
    }

    /// Inserts a key that is not there yet.
    pub(crate) fn insert_new(&mut self, key: K, value: V) {
        if let Some(map) = &mut self.large {
            map.insert(key, value);
        } else if self.small.len() < Self::LINEAR {
            self.small.push((key, value));
        } else {
            let mut map: FxMap<K, V> = self.small.drain(..).collect();
            map.insert(key, value);
            self.large = Some(map);
        }
    }

    pub(crate) fn clear(&mut self) {
        self.small.clear();
        self.large = None;
    }

    /// A map over a recycled vector (cleared here).
    pub(super) fn from_vec(mut small: Vec<(K, V)>) -> Self {
        small.clear();
        SmallMap { small, large: None }
    }

    /// Its vector, to recycle.
    pub(super) fn take_vec(&mut self) -> Vec<(K, V)> {
        self.large = None;
        std::mem::take(&mut self.small)
    }
}

/// The arguments of a compound node: inline up to three (every operator and most
/// domain functions), so building and hashing a signature allocates nothing.
#[derive(Clone, Debug)]
pub(crate) enum Args {
    Inline(u8, [NodeId; 3]),
    Heap(Box<[NodeId]>),
}

impl Args {
    pub(super) fn from_slice(ids: &[NodeId]) -> Args {
        if ids.len() <= 3 {
            let mut inline = [0; 3];
            inline[..ids.len()].copy_from_slice(ids);
            Args::Inline(ids.len() as u8, inline)
        } else {
            Args::Heap(ids.into())
        }
    }
}

impl std::ops::Deref for Args {
    type Target = [NodeId];

    fn deref(&self) -> &[NodeId] {
        match self {
            Args::Inline(len, inline) => &inline[..usize::from(*len)],
            Args::Heap(ids) => ids,
        }
    }
}

impl FromIterator<NodeId> for Args {
    fn from_iter<I: IntoIterator<Item = NodeId>>(iter: I) -> Args {
        let mut inline = [0; 3];
        let mut len = 0;
        let mut iter = iter.into_iter();
        for id in iter.by_ref() {
            if len == 3 {
                let mut heap = inline.to_vec();
                heap.push(id);
                heap.extend(iter);
                return Args::Heap(heap.into());
            }
            inline[len] = id;
            len += 1;
        }
        Args::Inline(len as u8, inline)
    }
}

impl PartialEq for Args {
    fn eq(&self, other: &Args) -> bool {
        **self == **other
    }
}

impl Eq for Args {}

impl Hash for Args {
    fn hash<H: Hasher>(&self, state: &mut H) {
        (**self).hash(state);
    }
}
