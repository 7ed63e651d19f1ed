//! Compute pipelines built on first use and kept, up to a capacity: past
//! it, the least recently used one is dropped. A process that evaluates
//! many curve shapes (each may get a specialised pipeline, 1.4-5 MB on
//! lavapipe) or many implicit expressions (a kernel each) then holds a
//! bounded set instead of every pipeline it ever built.

use std::collections::HashMap;
use std::hash::Hash;

/// Pipelines by key, with the use order needed to drop the least recent.
pub(super) struct PipelineCache<K, P = wgpu::ComputePipeline> {
    capacity: usize,
    /// Counts uses; an entry's stamp is the count at its last use.
    clock: u64,
    /// Pipelines kept so far, dropped ones included.
    built: usize,
    entries: HashMap<K, (P, u64)>,
}

impl<K: Eq + Hash + Clone, P: Clone> PipelineCache<K, P> {
    /// An empty cache that keeps at most `capacity` pipelines (at least one).
    pub(super) fn new(capacity: usize) -> Self {
        PipelineCache {
            capacity: capacity.max(1),
            clock: 0,
            built: 0,
            entries: HashMap::new(),
        }
    }

    /// The pipeline kept for `key`, now the most recently used.
    pub(super) fn get(&mut self, key: &K) -> Option<P> {
        self.clock += 1;
        let clock = self.clock;
        self.entries.get_mut(key).map(|(pipeline, used)| {
            *used = clock;
            pipeline.clone()
        })
    }

    /// Keeps a newly built `pipeline` for `key`, first dropping the least
    /// recently used entries while the cache is full. Callers keep their
    /// own handles, so a dropped pipeline still finishes its dispatches.
    pub(super) fn insert(&mut self, key: K, pipeline: P) {
        self.clock += 1;
        self.built += 1;
        while self.entries.len() >= self.capacity {
            let Some(oldest) = self
                .entries
                .iter()
                .min_by_key(|(_, (_, used))| *used)
                .map(|(key, _)| key.clone())
            else {
                break;
            };
            self.entries.remove(&oldest);
        }
        self.entries.insert(key, (pipeline, self.clock));
    }

    /// The pipeline to use for `key` once `built` has been built with the
    /// cache unlocked: one that another thread kept meanwhile (so that
    /// every caller shares one), else `built`, now kept.
    pub(super) fn keep(&mut self, key: K, built: P) -> P {
        if let Some(kept) = self.get(&key) {
            return kept;
        }
        self.insert(key, built.clone());
        built
    }

    /// Whether a pipeline is kept under a key that `matches`.
    pub(super) fn any_key(&self, matches: impl Fn(&K) -> bool) -> bool {
        self.entries.keys().any(matches)
    }

    /// Pipelines kept now.
    pub(super) fn kept(&self) -> usize {
        self.entries.len()
    }

    /// Pipelines kept so far, dropped ones included (a build that lost a
    /// race to [`PipelineCache::keep`] is not counted).
    pub(super) fn built(&self) -> usize {
        self.built
    }
}

#[cfg(test)]
mod tests {
    use super::PipelineCache;

    #[test]
    fn the_least_recently_used_pipeline_is_dropped_first() {
        let mut cache = PipelineCache::<u32, &str>::new(2);
        cache.insert(1, "one");
        cache.insert(2, "two");
        assert_eq!(cache.get(&1), Some("one"));
        // 2 is now the least recently used.
        cache.insert(3, "three");
        assert_eq!((cache.kept(), cache.built()), (2, 3));
        assert_eq!(cache.get(&2), None);
        assert_eq!(cache.get(&1), Some("one"));
        assert_eq!(cache.get(&3), Some("three"));
        cache.insert(4, "four");
        assert_eq!(cache.get(&1), None);
        assert!(cache.any_key(|k| *k == 3) && cache.any_key(|k| *k == 4));
        assert_eq!((cache.kept(), cache.built()), (2, 4));
        // A second build of a kept key gives the kept pipeline back.
        assert_eq!(cache.keep(4, "another four"), "four");
        assert_eq!(cache.keep(5, "five"), "five");
        assert_eq!(
            (cache.get(&5), cache.kept(), cache.built()),
            (Some("five"), 2, 5)
        );
    }

    #[test]
    fn a_capacity_of_zero_keeps_one() {
        let mut cache = PipelineCache::<u32, u32>::new(0);
        cache.insert(1, 10);
        cache.insert(2, 20);
        assert_eq!(
            (cache.get(&1), cache.get(&2), cache.kept()),
            (None, Some(20), 1)
        );
    }
}
