//! Per-thread scratch buffers of texels for the per-face encode: a face's cells, its extended
//! grid, the kernels' passes and each level are a few hundred KiB each, and allocating them
//! fresh per face cost zero-filling (calloc) and page faults for memory that is overwritten
//! anyway. Buffers go back to the thread's pool when a face is done and are taken again by
//! the next face on that thread.

use std::cell::RefCell;

use super::signal::Px;

/// Buffers kept per thread (a face holds fewer at once).
const KEEP: usize = 64;

thread_local! {
    static POOL: RefCell<Vec<Vec<Px>>> = const { RefCell::new(Vec::new()) };
}

/// A buffer of `n` texels holding values left from an earlier use (zeros where none reached):
/// for a caller that writes every texel before reading it. Not filling it is the point.
pub fn take(n: usize) -> Vec<Px> {
    let mut v = pop(n, |v| v.len());
    if v.len() >= n {
        v.truncate(n);
    } else {
        v.resize(n, [0.0; 4]);
    }
    v
}

/// An empty buffer with room for `n` texels (to be pushed or extended into).
pub fn take_empty(n: usize) -> Vec<Px> {
    let mut v = pop(n, |v| v.capacity());
    v.clear();
    v.reserve(n);
    v
}

/// A pooled buffer for `n` texels: the one whose `size` fits `n` most tightly, and not more
/// than twice `n` (none: a new one). A face asks for the sizes the face before it on the
/// thread asked for, so once each size is in the pool every buffer is reused at its own size.
/// [`take`] goes by length, not capacity: a buffer shortened much for a smaller use would be
/// filled again to regrow; [`take_empty`] by capacity, so as not to empty a sized one.
fn pop(n: usize, size: impl Fn(&Vec<Px>) -> usize) -> Vec<Px> {
    POOL.with(|p| {
        let mut p = p.try_borrow_mut().ok()?;
        let i = p
            .iter()
            .enumerate()
            .filter(|(_, v)| size(v) >= n && size(v) <= n.saturating_mul(2))
            .min_by_key(|(_, v)| size(v))
            .map(|(i, _)| i)?;
        Some(p.swap_remove(i))
    })
    .unwrap_or_default()
}

/// Gives a buffer back to this thread's pool.
pub fn give(v: Vec<Px>) {
    if v.capacity() == 0 {
        return;
    }
    POOL.with(|p| {
        if let Ok(mut p) = p.try_borrow_mut() {
            if p.len() < KEEP {
                p.push(v);
            }
        }
    });
}
