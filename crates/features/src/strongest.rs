/// Inserts `item` into `best`, kept sorted by decreasing `key`; when full, the weakest
/// is dropped (or `item`, if it is the weakest). The fixed-capacity top-N of the detectors.
pub(crate) fn insert_strongest<T, const N: usize>(
    best: &mut heapless::Vec<T, N>,
    item: T,
    key: impl Fn(&T) -> f32,
) {
    let k = key(&item);
    if best.is_full() {
        match best.last() {
            Some(last) if key(last) < k => {
                best.pop();
            }
            _ => return,
        }
    }
    let at = best.iter().position(|b| key(b) < k).unwrap_or(best.len());
    let _ = best.insert(at, item);
}

/// Adds `item` to `best` unordered while there is room (constant time), and keeps the
/// `N` strongest once it is full (ordered from then on); finish with [`sort_strongest`].
/// For detectors that find many candidates: sorted insertion moves half the vector on
/// every insert.
pub(crate) fn push_strongest<T, const N: usize>(
    best: &mut heapless::Vec<T, N>,
    item: T,
    key: impl Fn(&T) -> f32,
) {
    if !best.is_full() {
        let _ = best.push(item);
        return;
    }
    if !best.windows(2).all(|w| key(&w[0]) >= key(&w[1])) {
        sort_strongest(best, &key);
    }
    insert_strongest(best, item, key);
}

/// Orders `best` by decreasing `key` (NaN-free keys; ties in no particular order).
pub(crate) fn sort_strongest<T, const N: usize>(
    best: &mut heapless::Vec<T, N>,
    key: impl Fn(&T) -> f32,
) {
    best.sort_unstable_by(|a, b| key(b).total_cmp(&key(a)));
}

#[cfg(test)]
mod tests {
    use super::{insert_strongest, push_strongest, sort_strongest};

    #[test]
    fn pushing_then_sorting_keeps_the_strongest_like_sorted_insertion() {
        let keys = [3.0f32, 9.0, -1.0, 7.5, 7.5, 0.25, 12.0, 4.0, 8.0, 2.0, 11.0];
        for take in 1..=keys.len() {
            let (mut pushed, mut inserted) = (
                heapless::Vec::<f32, 4>::new(),
                heapless::Vec::<f32, 4>::new(),
            );
            for &k in &keys[..take] {
                push_strongest(&mut pushed, k, |v| *v);
                insert_strongest(&mut inserted, k, |v| *v);
            }
            sort_strongest(&mut pushed, |v| *v);
            assert_eq!(pushed, inserted, "after {take} keys");
        }
    }
}
