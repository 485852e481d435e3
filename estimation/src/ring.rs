//! Fixed-capacity ring buffer: storage allocated once at construction, never in the loop.

/// A ring buffer of `Copy` items with a capacity fixed at construction; pushing into a full buffer
/// overwrites the oldest item.
#[derive(Debug, Clone)]
pub struct Ring<T: Copy + Default> {
    buf: Vec<T>,
    head: usize,
    len: usize,
}

impl<T: Copy + Default> Ring<T> {
    /// A ring holding at most `capacity` items (at least 1).
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            buf: vec![T::default(); capacity.max(1)],
            head: 0,
            len: 0,
        }
    }

    /// Maximum number of items.
    pub fn capacity(&self) -> usize {
        self.buf.len()
    }

    /// Number of items held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Appends, overwriting the oldest item when full; returns the overwritten item.
    pub fn push(&mut self, item: T) -> Option<T> {
        let cap = self.buf.len();
        let idx = (self.head + self.len) % cap;
        if self.len == cap {
            let old = self.buf[idx];
            self.buf[idx] = item;
            self.head = (self.head + 1) % cap;
            Some(old)
        } else {
            self.buf[idx] = item;
            self.len += 1;
            None
        }
    }

    /// The oldest item.
    pub fn front(&self) -> Option<T> {
        (self.len > 0).then(|| self.buf[self.head])
    }

    /// Removes and returns the oldest item.
    pub fn pop_front(&mut self) -> Option<T> {
        let item = self.front()?;
        self.head = (self.head + 1) % self.buf.len();
        self.len -= 1;
        Some(item)
    }

    /// Removes everything.
    pub fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
    }

    /// Items oldest first.
    pub fn iter(&self) -> impl Iterator<Item = T> + '_ {
        let cap = self.buf.len();
        (0..self.len).map(move |k| self.buf[(self.head + k) % cap])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overwrites_oldest_when_full() {
        let mut r = Ring::with_capacity(3);
        assert_eq!(r.push(1), None);
        r.push(2);
        r.push(3);
        assert_eq!(r.push(4), Some(1));
        assert_eq!(r.iter().collect::<Vec<_>>(), vec![2, 3, 4]);
        assert_eq!(r.pop_front(), Some(2));
        r.push(5);
        assert_eq!(r.iter().collect::<Vec<_>>(), vec![3, 4, 5]);
        r.clear();
        assert!(r.is_empty() && r.front().is_none());
    }
}
