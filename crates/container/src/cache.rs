//! A small bounded cache of decoded chunks, least recently used out first.

use std::collections::HashMap;
use std::sync::Arc;

/// (section index, chunk index).
type Key = (usize, u32);
/// Last-use tick and the decoded bytes.
type Slot = (u64, Arc<Vec<u8>>);

/// Decoded chunks keyed by (section index, chunk index), bounded in bytes.
pub(crate) struct ChunkCache {
    budget: u64,
    used: u64,
    tick: u64,
    map: HashMap<Key, Slot>,
}

impl ChunkCache {
    pub(crate) fn new(budget: u64) -> Self {
        ChunkCache {
            budget,
            used: 0,
            tick: 0,
            map: HashMap::new(),
        }
    }

    pub(crate) fn get(&mut self, key: Key) -> Option<Arc<Vec<u8>>> {
        self.tick += 1;
        let tick = self.tick;
        self.map.get_mut(&key).map(|(t, v)| {
            *t = tick;
            v.clone()
        })
    }

    pub(crate) fn contains(&self, key: Key) -> bool {
        self.map.contains_key(&key)
    }

    /// Inserts a chunk, evicting the least recently used ones to stay within budget. A chunk
    /// larger than the whole budget is not kept.
    pub(crate) fn insert(&mut self, key: Key, value: Arc<Vec<u8>>) {
        let size = value.len() as u64;
        if size > self.budget {
            return;
        }
        while self.used + size > self.budget {
            let Some((&oldest, _)) = self.map.iter().min_by_key(|(_, (t, _))| *t) else {
                break;
            };
            if let Some((_, v)) = self.map.remove(&oldest) {
                self.used -= v.len() as u64;
            }
        }
        self.tick += 1;
        if let Some((_, old)) = self.map.insert(key, (self.tick, value)) {
            self.used -= old.len() as u64;
        }
        self.used += size;
    }
}
