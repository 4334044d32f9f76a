//! The queue both route optimisers work from: which nodes belong to the tour being optimised,
//! and which of those wait to be looked at again.
//!
//! Both are stamps rather than flags, so starting on the next tour is O(1) however many nodes
//! the problem has; a solve optimises thousands of tours with one queue.

use std::collections::VecDeque;

pub struct WorkQueue {
    /// `member[node] == stamp` iff the node is a task of the current tour.
    member: Vec<u32>,
    /// `queued[node] == stamp` iff the node waits in `queue`.
    queued: Vec<u32>,
    stamp: u32,
    queue: VecDeque<u32>,
}

impl WorkQueue {
    pub fn new(nodes: usize) -> WorkQueue {
        WorkQueue {
            member: vec![0; nodes],
            queued: vec![0; nodes],
            stamp: 0,
            queue: VecDeque::new(),
        }
    }

    /// Starts on `tour`: its tasks become the members, and nothing waits.
    pub fn begin(&mut self, tour: &[u32]) {
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.member.iter_mut().for_each(|s| *s = 0);
            self.queued.iter_mut().for_each(|s| *s = 0);
            self.stamp = 1;
        }
        for &t in tour {
            self.member[t as usize] = self.stamp;
        }
        self.queue.clear();
    }

    #[inline]
    pub fn is_member(&self, node: usize) -> bool {
        self.member[node] == self.stamp
    }

    /// Queues `node` if it is a member and not waiting already; depots and other tours' tasks
    /// are ignored, so callers may push whatever a move touched.
    pub fn push(&mut self, node: usize) {
        if self.is_member(node) && self.queued[node] != self.stamp {
            self.queued[node] = self.stamp;
            self.queue.push_back(node as u32);
        }
    }

    pub fn pop(&mut self) -> Option<usize> {
        let node = self.queue.pop_front()? as usize;
        self.queued[node] = 0;
        Some(node)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_members_wait_once_each_and_a_new_tour_starts_empty() {
        let mut q = WorkQueue::new(10);
        q.begin(&[3, 5]);
        for node in [3, 1, 5, 3, 7] {
            q.push(node);
        }
        assert_eq!((q.pop(), q.pop(), q.pop()), (Some(3), Some(5), None));
        q.push(3);
        q.begin(&[1]);
        assert!(!q.is_member(3) && q.is_member(1));
        assert_eq!(q.pop(), None);
    }
}
