//! An evenly spaced sketch of a stream too long to hold: every `every`-th item by its index in
//! the whole stream; when the sketch reaches its size, every other kept item is dropped and the
//! spacing doubled, so what is kept always spans the whole stream evenly. The streamed reads'
//! checks of the field's size and the bounded maps' calibration checks keep one each.

/// Every `every`-th item offered, at most `full` of them (see the module).
#[derive(Clone, Debug)]
pub struct EvenSketch<T> {
    kept: Vec<T>,
    every: usize,
    seen: usize,
    full: usize,
}

impl<T: Copy> EvenSketch<T> {
    /// A sketch that thins itself when it holds `full` items.
    pub fn new(full: usize) -> EvenSketch<T> {
        EvenSketch {
            kept: Vec::new(),
            every: 1,
            seen: 0,
            full: full.max(2),
        }
    }

    /// Offers the next items of the stream, in order. Steps from one kept item to the next
    /// rather than asking of each one; where the items are cut into calls does not matter.
    pub fn offer_all(&mut self, items: &[T]) {
        // The first item here whose index in the stream is a multiple of `every`.
        let mut i = (self.every - self.seen % self.every) % self.every;
        while let Some(s) = items.get(i) {
            self.kept.push(*s);
            if self.kept.len() >= self.full {
                let mut k = 0;
                self.kept.retain(|_| {
                    k += 1;
                    k % 2 == 1
                });
                self.every *= 2;
                // The next multiple of the new spacing after this item.
                let at = self.seen + i;
                i = (at / self.every + 1) * self.every - self.seen;
            } else {
                i += self.every;
            }
        }
        self.seen += items.len();
    }

    /// Offers the next item of the stream.
    pub fn offer(&mut self, item: T) {
        self.offer_all(std::slice::from_ref(&item));
    }

    /// The items kept, in stream order.
    pub fn kept(&self) -> &[T] {
        &self.kept
    }

    /// The items kept, taken out (the sketch starts again empty at the same spacing).
    pub fn take(&mut self) -> Vec<T> {
        std::mem::take(&mut self.kept)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sketch as first defined: each item asked whether its index is a multiple of the
    /// spacing; every other one kept and the spacing doubled when full.
    fn sketch_by_item(n: usize, full: usize) -> Vec<usize> {
        let (mut sketch, mut every) = (Vec::new(), 1);
        for i in 0..n {
            if i % every == 0 {
                sketch.push(i);
                if sketch.len() >= full {
                    let mut k = 0;
                    sketch.retain(|_| {
                        k += 1;
                        k % 2 == 1
                    });
                    every *= 2;
                }
            }
        }
        sketch
    }

    #[test]
    fn a_sketch_taken_in_pieces_is_the_sketch_taken_item_by_item() {
        let full = 1000;
        let n = 3 * full * 7 + 12_345;
        let items: Vec<usize> = (0..n).collect();
        // Pieces of uneven lengths, some shorter than the spacing the sketch reaches.
        for lens in [&[1usize, 2, 3][..], &[100_003], &[7, 4096, 1]] {
            let mut s = EvenSketch::new(full);
            let (mut at, mut k) = (0, 0);
            while at < n {
                let len = lens[k % lens.len()].min(n - at);
                s.offer_all(&items[at..at + len]);
                at += len;
                k += 1;
            }
            assert_eq!(s.kept(), sketch_by_item(n, full), "pieces of {lens:?}");
        }
        let mut one = EvenSketch::new(full);
        items.iter().for_each(|&i| one.offer(i));
        assert_eq!(one.kept(), sketch_by_item(n, full));
    }
}
