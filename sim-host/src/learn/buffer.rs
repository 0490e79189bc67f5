//! The replay buffer of DQN training: a ring of the last `capacity`
//! transitions, sampled uniformly with replacement from a seeded RNG, so a
//! seed fixes every batch.

use crate::episode::env::State;
use objsearch_core::util::rng::Rng;
use std::sync::Arc;

/// One decision-level transition `(s_t, g_t, r_t, s_{t+1})`.
#[derive(Clone, Debug, PartialEq)]
pub struct Transition {
    /// `s_t` (shared with the previous transition's `next`).
    pub state: Arc<State>,
    /// The goal cell `g_t`.
    pub action: u16,
    /// `r_t`.
    pub reward: f32,
    /// `s_{t+1}`; `None` if the episode ended (terminal).
    pub next: Option<Arc<State>>,
}

/// A ring buffer of at most `capacity` items: once full, each push replaces
/// the oldest.
#[derive(Clone, Debug)]
pub struct ReplayBuffer<T = Transition> {
    items: Vec<T>,
    capacity: usize,
    /// Where the next push goes once full (the oldest item).
    head: usize,
}

impl<T> ReplayBuffer<T> {
    /// An empty buffer holding at most `capacity` items (at least 1).
    pub fn new(capacity: usize) -> Self {
        Self {
            items: Vec::new(),
            capacity: capacity.max(1),
            head: 0,
        }
    }

    /// Items held.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// Whether the buffer is empty.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Store `item`, replacing the oldest once full.
    pub fn push(&mut self, item: T) {
        if self.items.len() < self.capacity {
            self.items.push(item);
        } else {
            self.items[self.head] = item;
            self.head = (self.head + 1) % self.capacity;
        }
    }

    /// `n` items drawn uniformly with replacement (none if empty).
    pub fn sample(&self, n: usize, rng: &mut Rng) -> Vec<&T> {
        if self.items.is_empty() {
            return Vec::new();
        }
        (0..n)
            .map(|_| &self.items[rng.below(self.items.len() as u32) as usize])
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_buffer_replaces_its_oldest_items_in_order() {
        let mut b = ReplayBuffer::new(3);
        for i in 0..5 {
            b.push(i);
        }
        assert_eq!(b.len(), 3);
        let mut held: Vec<i32> = b
            .sample(200, &mut Rng::new(1))
            .into_iter()
            .copied()
            .collect();
        held.sort();
        held.dedup();
        assert_eq!(held, vec![2, 3, 4]);
    }

    #[test]
    fn sampling_is_fixed_by_the_seed() {
        let mut b = ReplayBuffer::new(100);
        for i in 0..100 {
            b.push(i);
        }
        let a = b.sample(32, &mut Rng::new(7));
        assert_eq!(a, b.sample(32, &mut Rng::new(7)));
        assert_ne!(a, b.sample(32, &mut Rng::new(8)));
        assert!(ReplayBuffer::<u8>::new(4)
            .sample(3, &mut Rng::new(1))
            .is_empty());
    }
}
