//! The batched per-face pass and where its levels go: the [`LevelSink`] trait, the first
//! write error in a fixed order, and pass 1, which encodes each class's faces in batches
//! into reused buffers and writes each batch while the next one encodes.

use rayon::prelude::*;

use super::{ArrayKind, Ctx, Kept, Targets, TextureArray};

/// Where [`encode_streamed`](super::encode_streamed) puts the level data of the corner-sampled, cell-centred and
/// bordered arrays: `put(array, level, offset, bytes)` places `bytes` at byte `offset` of level
/// `level` of the array at index `array` of [`Encoded::arrays`](super::Encoded::arrays). Each byte of every streamed
/// level is put once, in no particular order, from several threads — except, where the
/// corner-sampled level 0 does not fit the memory budget and the sink [`can_read`]
/// (Self::can_read), that level: put as made, read back after the boundary agreement and put
/// again with its edges agreed.
pub trait LevelSink: Sync {
    /// Called once, before any `put`, with every array (those streamed without level data).
    fn open(&mut self, arrays: &[TextureArray]) -> Result<(), crate::output::OutputError>;
    fn put(
        &self,
        array: usize,
        level: usize,
        offset: u64,
        bytes: &[u8],
    ) -> Result<(), crate::output::OutputError>;
    /// Puts a whole level at once, handing its buffer over: a sink that keeps levels in
    /// memory takes it as it is, where copying it would hold the level twice.
    fn put_level(
        &self,
        array: usize,
        level: usize,
        bytes: Vec<u8>,
    ) -> Result<(), crate::output::OutputError> {
        self.put(array, level, 0, &bytes)
    }
    /// Whether [`get`](Self::get) reads back what was put.
    fn can_read(&self) -> bool {
        false
    }
    /// Fills `buf` with the bytes put at (array, level, offset).
    fn get(
        &self,
        _array: usize,
        _level: usize,
        _offset: u64,
        _buf: &mut [u8],
    ) -> Result<(), crate::output::OutputError> {
        Err(
            crate::output::OutputErrorKind::InvalidTexture("the sink cannot read back".into())
                .into(),
        )
    }
}

/// The in-memory sink: keeps every level put, so that [`encode`](super::encode) is the
/// streamed encoding into memory (one code path), and reads back what was put. A level's
/// buffer is made at its first put (or handed over whole), not at `open`: the kept
/// corner-sampled level 0 comes whole after pass 2, and a buffer made for it up front held it
/// twice.
#[derive(Default)]
pub(super) struct MemorySink {
    /// Per array given to `open`, per level (none for arrays that hold their own levels).
    levels: Vec<Vec<MemoryLevel>>,
}

/// A level's length and its bytes (empty until its first put).
type MemoryLevel = (usize, std::sync::Mutex<Vec<u8>>);

impl MemorySink {
    /// Hands the levels put to the arrays they were put for (those streamed).
    pub(super) fn fill(self, arrays: &mut [TextureArray]) {
        for (a, levels) in arrays.iter_mut().zip(self.levels) {
            if a.streamed {
                a.levels = levels
                    .into_iter()
                    .map(|(len, l)| {
                        let l = l.into_inner().unwrap_or_else(|p| p.into_inner());
                        // A level never put reads as zeros, as a level made up front did.
                        if l.len() == len {
                            l
                        } else {
                            vec![0u8; len]
                        }
                    })
                    .collect();
                a.streamed = false;
            }
        }
    }

    fn level(
        &self,
        array: usize,
        level: usize,
        offset: u64,
        len: usize,
    ) -> Result<(&MemoryLevel, std::ops::Range<usize>), crate::output::OutputError> {
        let l = self.levels.get(array).and_then(|a| a.get(level));
        let start = usize::try_from(offset).ok();
        match (l, start) {
            (Some(l), Some(start)) => Ok((l, start..start.saturating_add(len))),
            _ => Err(crate::output::OutputErrorKind::InvalidTexture(format!(
                "no level {level} of array {array}"
            ))
            .into()),
        }
    }
}

impl LevelSink for MemorySink {
    fn open(&mut self, arrays: &[TextureArray]) -> Result<(), crate::output::OutputError> {
        self.levels = arrays
            .iter()
            .map(|a| {
                if !a.streamed {
                    return Vec::new();
                }
                (0..a.levels.len())
                    .map(|l| (a.level_len(l), std::sync::Mutex::new(Vec::new())))
                    .collect()
            })
            .collect();
        Ok(())
    }

    fn put(
        &self,
        array: usize,
        level: usize,
        offset: u64,
        bytes: &[u8],
    ) -> Result<(), crate::output::OutputError> {
        let ((len, l), r) = self.level(array, level, offset, bytes.len())?;
        let mut l = l.lock().unwrap_or_else(|p| p.into_inner());
        if l.is_empty() {
            *l = zeroed_large(*len);
        }
        match l.get_mut(r) {
            Some(dst) => {
                dst.copy_from_slice(bytes);
                Ok(())
            }
            None => Err(crate::output::OutputErrorKind::InvalidTexture(format!(
                "bytes past level {level} of array {array}"
            ))
            .into()),
        }
    }

    fn put_level(
        &self,
        array: usize,
        level: usize,
        bytes: Vec<u8>,
    ) -> Result<(), crate::output::OutputError> {
        let ((len, l), _) = self.level(array, level, 0, bytes.len())?;
        let mut l = l.lock().unwrap_or_else(|p| p.into_inner());
        if l.is_empty() && bytes.len() == *len {
            *l = bytes;
            return Ok(());
        }
        drop(l);
        self.put(array, level, 0, &bytes)
    }

    fn can_read(&self) -> bool {
        true
    }

    fn get(
        &self,
        array: usize,
        level: usize,
        offset: u64,
        buf: &mut [u8],
    ) -> Result<(), crate::output::OutputError> {
        let ((len, l), r) = self.level(array, level, offset, buf.len())?;
        let l = l.lock().unwrap_or_else(|p| p.into_inner());
        if l.is_empty() && r.end <= *len {
            // Not put yet: zeros.
            buf.fill(0);
            return Ok(());
        }
        match l.get(r) {
            Some(src) => {
                buf.copy_from_slice(src);
                Ok(())
            }
            None => Err(crate::output::OutputErrorKind::InvalidTexture(format!(
                "bytes past level {level} of array {array}"
            ))
            .into()),
        }
    }
}

/// A zeroed buffer of `len` bytes with its pages mapped in one call (Linux 5.14+
/// `MADV_POPULATE_WRITE`) rather than one page fault per 4 KiB page on first touch: the kept
/// corner-sampled level 0 of the 4,096-face benchmark input (272 MB) took 66k faults, a tenth
/// of the encode's time in the kernel. (Transparent huge pages instead cost more in
/// compaction than they saved.) Where the call is refused the pages fault in as before.
pub(super) fn zeroed_large(len: usize) -> Vec<u8> {
    let v = vec![0u8; len];
    #[cfg(target_os = "linux")]
    if let Some((start, n)) = populate_range(v.as_ptr() as usize, len) {
        // Miri has no madvise (a system call it does not model); the advice changes no byte,
        // so what runs under Miri is the same buffer and the range the call would be given.
        #[cfg(not(miri))]
        // SAFETY: advice on whole pages inside v's allocation (populate_range), which stays
        // valid and zeroed (populating maps zero pages for writing); no memory is read or
        // written.
        unsafe {
            libc::madvise(start as *mut libc::c_void, n, libc::MADV_POPULATE_WRITE);
        }
        #[cfg(miri)]
        let _ = (start, n);
    }
    v
}

/// The whole 4 KiB pages inside the `len` bytes at address `p`, as (start address, bytes),
/// where they are worth one call (over 1 MiB).
fn populate_range(p: usize, len: usize) -> Option<(usize, usize)> {
    const PAGE: usize = 4096;
    let (start, end) = (p.next_multiple_of(PAGE), (p + len) / PAGE * PAGE);
    (end > start + (1 << 20)).then(|| (start, end - start))
}

/// Where pass 2 finds the corner-sampled level 0 (§4.2) whose edges
/// it agrees.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Level0 {
    /// Kept in memory from pass 1 (it fits half the memory budget).
    Kept,
    /// Put in pass 1, read back from the sink.
    ReadBack,
    /// Made again, face by face.
    Remade,
}

/// The first sink error in (array, level, offset) order, so that the error reported does not
/// depend on the thread timing.
#[derive(Default)]
pub(super) struct FirstError(std::sync::Mutex<Option<(SinkKey, crate::output::OutputError)>>);

/// Where a sink write went: (array, level, byte offset).
type SinkKey = (usize, usize, u64);

impl FirstError {
    pub(super) fn failed(&self) -> bool {
        self.0.lock().map_or(true, |e| e.is_some())
    }
    pub(super) fn put(
        &self,
        sink: &dyn LevelSink,
        array: usize,
        level: usize,
        offset: u64,
        bytes: &[u8],
    ) {
        if let Err(e) = sink.put(array, level, offset, bytes) {
            self.fail((array, level, offset), e);
        }
    }
    pub(super) fn fail(&self, key: SinkKey, e: crate::output::OutputError) {
        if let Ok(mut first) = self.0.lock() {
            if first.as_ref().is_none_or(|(k, _)| key < *k) {
                *first = Some((key, e));
            }
        }
    }
    pub(super) fn into_result(self) -> Result<(), crate::output::OutputError> {
        match self.0.into_inner() {
            Ok(Some((_, e))) => Err(e),
            Ok(None) => Ok(()),
            Err(p) => p.into_inner().map_or(Ok(()), |(_, e)| Err(e)),
        }
    }
}

/// One streamed level of one class array: (array index, level, kind, bytes per slice).
type Part = (usize, usize, ArrayKind, usize);

/// Pass 1 with the levels streamed to `sink`: per class, batches of slices are encoded into
/// reused buffers, each batch written while the next one encodes. The corner-sampled level 0,
/// whose edges pass 2 changes, stays in memory ([`Level0::Kept`]), is written with the rest
/// ([`Level0::ReadBack`]), or goes to a scratch buffer for its boundary only
/// ([`Level0::Remade`]). Returns every face's boundary (the edges pass 2 agrees).
pub(super) fn stream_pass1(
    ctx: &Ctx<'_>,
    arrays: &mut [TextureArray],
    sink: &dyn LevelSink,
    errors: &FirstError,
    progress: &(dyn Fn() + Sync),
    level0: Level0,
) -> Vec<Kept> {
    let keep_l0 = level0 == Level0::Kept;
    /// Bytes of one batch's buffers.
    const BATCH_BYTES: usize = 16 << 20;
    let plan = ctx.plan;
    let mut boundaries: Vec<Kept> = (0..plan.faces.len()).map(|_| Kept::default()).collect();
    for (ci, class) in plan.classes.iter().enumerate() {
        let n = class.faces.len();
        let find = |k: ArrayKind| {
            arrays
                .iter()
                .position(|a| a.kind == k && a.class == Some(ci as u32) && a.streamed)
        };
        let (ic, il, ib) = (
            find(ArrayKind::Corner),
            find(ArrayKind::Cell),
            find(ArrayKind::Bordered),
        );
        let mut parts: Vec<Part> = Vec::new();
        for i in [ic, il, ib].into_iter().flatten() {
            let a = &arrays[i];
            let first = usize::from(a.kind == ArrayKind::Corner && level0 != Level0::ReadBack);
            for l in first..a.levels.len() {
                parts.push((i, l, a.kind, a.level_len(l) / n));
            }
        }
        if n == 0 || (parts.is_empty() && ic.is_none()) {
            continue;
        }
        let per_slice: usize = parts.iter().map(|p| p.3).sum();
        let batch = (BATCH_BYTES / per_slice.max(1)).clamp(1, n);
        let mut bufs: [Vec<Vec<u8>>; 2] =
            [0, 1].map(|_| parts.iter().map(|p| zeroed_large(p.3 * batch)).collect());
        let l0_slice = match ic {
            Some(i) if level0 != Level0::ReadBack => arrays[i].level_len(0) / n,
            _ => 0,
        };
        let mut l0 = match ic.filter(|_| l0_slice > 0) {
            Some(i) if keep_l0 => std::mem::take(&mut arrays[i].levels[0]),
            Some(_) => zeroed_large(batch * l0_slice),
            None => Vec::new(),
        };
        let write = |buf: &[Vec<u8>], s0: usize, m: usize| {
            for (k, &(i, l, _, lb)) in parts.iter().enumerate() {
                errors.put(sink, i, l, (s0 * lb) as u64, &buf[k][..m * lb]);
            }
        };
        // The batch in bufs[1], written while bufs[0] encodes.
        let mut pending: Option<(usize, usize)> = None;
        for s0 in (0..n).step_by(batch) {
            let s1 = (s0 + batch).min(n);
            let [cur, prev] = &mut bufs;
            let l0_part = if keep_l0 {
                &mut l0[s0 * l0_slice..s1 * l0_slice]
            } else {
                &mut l0[..(s1 - s0) * l0_slice]
            };
            let (_, done) = rayon::join(
                || {
                    if let Some((p0, pm)) = pending {
                        write(prev, p0, pm);
                    }
                },
                || {
                    encode_batch(
                        ctx,
                        &class.faces[s0..s1],
                        cur,
                        &parts,
                        l0_part,
                        l0_slice,
                        progress,
                    )
                },
            );
            for (f, b) in done {
                boundaries[f] = b;
            }
            pending = Some((s0, s1 - s0));
            bufs.swap(0, 1);
            if errors.failed() {
                break;
            }
        }
        if let Some((p0, pm)) = pending {
            write(&bufs[1], p0, pm);
        }
        if let Some(i) = ic.filter(|_| keep_l0) {
            arrays[i].levels[0] = l0;
        }
    }
    boundaries
}

/// Encodes the faces of one batch of slices into `bufs` (one per part, slice after slice) and
/// their corner-sampled level 0 into `l0` (`l0_slice` bytes per slice, none without a corner
/// array).
pub(super) fn encode_batch(
    ctx: &Ctx<'_>,
    faces: &[u32],
    bufs: &mut [Vec<u8>],
    parts: &[Part],
    l0: &mut [u8],
    l0_slice: usize,
    progress: &(dyn Fn() + Sync),
) -> Vec<(usize, Kept)> {
    let m = faces.len();
    let mut per: Vec<Targets<'_>> = (0..m).map(|_| Targets::default()).collect();
    if l0_slice > 0 {
        for (t, chunk) in per.iter_mut().zip(l0.chunks_exact_mut(l0_slice)) {
            t.corner.push(chunk);
        }
    }
    // Parts are in level order per array, after the corner level 0: the targets' order.
    for (buf, &(_, _, kind, lb)) in bufs.iter_mut().zip(parts) {
        for (t, chunk) in per.iter_mut().zip(buf[..m * lb].chunks_exact_mut(lb)) {
            match kind {
                ArrayKind::Corner => t.corner.push(chunk),
                ArrayKind::Cell => t.cell.push(chunk),
                _ => t.bordered.push(chunk),
            }
        }
    }
    per.into_par_iter()
        .zip(faces)
        .map(|(mut t, &f)| {
            let f = f as usize;
            let b = ctx.encode_face(f, &mut t);
            progress();
            (f, b)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The buffer is `len` zeros whatever its size, and the pages advised lie inside it: the
    /// range is taken as a slice of the buffer and written (out of bounds would panic here and
    /// be undefined behaviour for the kernel call; Miri checks the slice).
    #[test]
    fn zeroed_large_is_zeroed_and_advises_only_its_own_pages() {
        for len in [0, 1, 4095, (1 << 20) + 3 * 4096 + 17, (3 << 20) + 5] {
            let mut v = zeroed_large(len);
            assert_eq!(v.len(), len);
            assert!(v.iter().all(|&b| b == 0), "len {len}");
            let base = v.as_ptr() as usize;
            match populate_range(base, len) {
                Some((start, n)) => {
                    assert!(len > 1 << 20, "len {len}");
                    assert_eq!(start % 4096, 0);
                    assert_eq!(n % 4096, 0);
                    let pages = &mut v[start - base..start - base + n];
                    pages.fill(1);
                    assert!(n + 2 * 4096 > len, "len {len}: {n} bytes advised");
                }
                None => assert!(len < (1 << 20) + 2 * 4096, "len {len}"),
            }
        }
    }

    #[test]
    fn populate_range_stays_inside() {
        assert_eq!(populate_range(4096, 1 << 20), None);
        assert_eq!(
            populate_range(4096, (1 << 20) + 4096),
            Some((4096, (1 << 20) + 4096))
        );
        // Unaligned: one page less than the bytes, which is then not over 1 MiB.
        assert_eq!(populate_range(1, (1 << 20) + 4096), None);
        // Unaligned at both ends: the whole pages between.
        assert_eq!(
            populate_range(100, (2 << 20) + 4000),
            Some((4096, (2 << 20)))
        );
    }
}
