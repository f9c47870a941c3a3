//! Splitting a long pass over samples across the cores (pure: scoped threads, no I/O).

/// Applies `f` to consecutive chunks of `items` on all available cores and returns the results
/// in order. Below `min_per_thread` items per core it runs on the calling thread.
pub fn map_chunks<T: Sync, R: Send>(
    items: &[T],
    min_per_thread: usize,
    f: impl Fn(&[T]) -> R + Sync,
) -> Vec<R> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = (items.len() / min_per_thread.max(1)).clamp(1, cores);
    if threads == 1 {
        return vec![f(items)];
    }
    let chunk = items.len().div_ceil(threads);
    std::thread::scope(|scope| {
        let f = &f;
        let handles: Vec<_> = items
            .chunks(chunk)
            .map(|c| scope.spawn(move || f(c)))
            .collect();
        handles
            .into_iter()
            .map(|h| match h.join() {
                Ok(r) => r,
                Err(panic) => std::panic::resume_unwind(panic),
            })
            .collect()
    })
}

/// `f` of every item, computed on all cores, in order.
pub fn map_each<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    map_chunks(items, 100_000, |c| c.iter().map(&f).collect::<Vec<R>>())
        .into_iter()
        .flatten()
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_come_back_in_order() {
        let v: Vec<u64> = (0..1_000_000).collect();
        let firsts = map_chunks(&v, 1000, |c| c[0]);
        assert!(firsts.windows(2).all(|w| w[0] < w[1]), "{firsts:?}");
        assert_eq!(map_each(&v, |x| *x), v);
        assert_eq!(map_each(&v, |x| x * 2)[999_999], 1_999_998);
        assert_eq!(map_chunks(&v[..10], 1000, |c| c.len()), vec![10]);
    }
}
