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
