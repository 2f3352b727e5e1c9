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

/// What pass 1 writes of one class: its streamed levels, and where its corner-sampled level 0
/// goes (`l0_slice` bytes per slice; 0 where it is streamed with the rest or there is none).
struct ClassParts {
    parts: Vec<Part>,
    per_slice: usize,
    l0_slice: usize,
    corner: Option<usize>,
}

impl ClassParts {
    /// Bytes a slice takes in a round's buffer (the kept level 0 is not in it).
    fn round_bytes(&self, keep_l0: bool) -> usize {
        self.per_slice + if keep_l0 { 0 } else { self.l0_slice }
    }
}

/// One round of pass 1: the faces with ids in `faces`, and per class they fall in, its
/// slices `s0..s1` (contiguous: a class's slices are in face id order).
struct Round {
    faces: std::ops::Range<usize>,
    slices: Vec<(usize, usize, usize)>,
    bytes: usize,
}

/// Pass 1 with the levels streamed to `sink`. The faces are visited in id order, in rounds of
/// about 16 MB of slices across every class, each round encoded into a reused buffer and
/// written while the next one encodes. Face id order keeps neighbours close (a mesh's faces
/// come in runs of neighbours), so a face left in the file is decoded about once: the texel
/// cache still holds it when its neighbours need its edge. Class by class, the faces of an
/// asset of mixed resolutions were visited far from their neighbours, and were decoded four
/// times each on the 65,536-face mixed benchmark asset. The corner-sampled level 0, whose
/// edges pass 2 changes, stays in memory ([`Level0::Kept`]), is written with the rest
/// ([`Level0::ReadBack`]), or goes to the round's buffer for its boundary only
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
    /// Bytes of one round's buffer (at least one face's slices).
    const ROUND_BYTES: usize = 16 << 20;
    let plan = ctx.plan;
    let mut boundaries: Vec<Kept> = (0..plan.faces.len()).map(|_| Kept::default()).collect();
    let classes: Vec<Option<ClassParts>> = plan
        .classes
        .iter()
        .enumerate()
        .map(|(ci, class)| {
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
                    parts.push((i, l, a.kind, a.level_len(l) / n.max(1)));
                }
            }
            if n == 0 || (parts.is_empty() && ic.is_none()) {
                return None;
            }
            let l0_slice = match ic {
                Some(i) if level0 != Level0::ReadBack => arrays[i].level_len(0) / n,
                _ => 0,
            };
            Some(ClassParts {
                per_slice: parts.iter().map(|p| p.3).sum(),
                parts,
                l0_slice,
                corner: ic,
            })
        })
        .collect();
    // [`Level0::Kept`]: per class, its whole corner-sampled level 0, filled slice by slice.
    let mut kept_l0: Vec<Vec<u8>> = classes
        .iter()
        .map(|cp| match cp {
            Some(ClassParts {
                corner: Some(i),
                l0_slice,
                ..
            }) if keep_l0 && *l0_slice > 0 => std::mem::take(&mut arrays[*i].levels[0]),
            _ => Vec::new(),
        })
        .collect();

    // Rounds of faces in id order, cut where their slices reach ROUND_BYTES.
    let mut rounds: Vec<Round> = Vec::new();
    let mut open: Option<Round> = None;
    for (f, pf) in plan.faces.iter().enumerate() {
        let c = pf.class as usize;
        let Some(cp) = classes.get(c).and_then(Option::as_ref) else {
            continue;
        };
        let r = open.get_or_insert_with(|| Round {
            faces: f..f,
            slices: Vec::new(),
            bytes: 0,
        });
        r.faces.end = f + 1;
        let s = pf.slice as usize;
        match r.slices.iter_mut().find(|x| x.0 == c) {
            Some(x) => x.2 = s + 1,
            None => r.slices.push((c, s, s + 1)),
        }
        r.bytes += cp.round_bytes(keep_l0);
        if r.bytes >= ROUND_BYTES {
            rounds.extend(open.take());
        }
    }
    rounds.extend(open.take());
    for r in &mut rounds {
        // Class order within the buffer: the order the sink's writes come in.
        r.slices.sort_unstable();
    }

    let most = rounds.iter().map(|r| r.bytes).max().unwrap_or(0);
    let mut bufs: [Vec<u8>; 2] = [zeroed_large(most), zeroed_large(most)];
    let write = |classes: &[Option<ClassParts>], r: &Round, buf: &[u8]| {
        let mut at = 0;
        for &(c, s0, s1) in &r.slices {
            let Some(cp) = &classes[c] else { continue };
            let m = s1 - s0;
            if !keep_l0 {
                at += m * cp.l0_slice;
            }
            for &(i, l, _, lb) in &cp.parts {
                errors.put(sink, i, l, (s0 * lb) as u64, &buf[at..at + m * lb]);
                at += m * lb;
            }
        }
    };
    // The round in bufs[1], written while bufs[0] encodes.
    let mut pending: Option<usize> = None;
    for (k, r) in rounds.iter().enumerate() {
        let [cur, prev] = &mut bufs;
        let (_, done) = rayon::join(
            || {
                if let Some(p) = pending {
                    write(&classes, &rounds[p], prev);
                }
            },
            || encode_round(ctx, &classes, &mut kept_l0, r, cur, keep_l0, progress),
        );
        for (f, b) in done {
            boundaries[f] = b;
        }
        pending = Some(k);
        bufs.swap(0, 1);
        if errors.failed() {
            break;
        }
    }
    if let Some(p) = pending {
        write(&classes, &rounds[p], &bufs[1]);
    }
    for (cp, l0) in classes.iter().zip(kept_l0) {
        if let Some(ClassParts {
            corner: Some(i),
            l0_slice,
            ..
        }) = cp
        {
            if keep_l0 && *l0_slice > 0 {
                arrays[*i].levels[0] = l0;
            }
        }
    }
    boundaries
}

/// Encodes the faces of one round into `buf` (per class in the round: its corner-sampled
/// level 0 unless kept, then each part, slice after slice) and, with `keep_l0`, their
/// corner-sampled level 0 into the class's kept level.
fn encode_round<'b>(
    ctx: &Ctx<'_>,
    classes: &[Option<ClassParts>],
    kept_l0: &'b mut [Vec<u8>],
    r: &Round,
    buf: &'b mut [u8],
    keep_l0: bool,
    progress: &(dyn Fn() + Sync),
) -> Vec<(usize, Kept)> {
    let plan = ctx.plan;
    let mut per: Vec<(u32, Targets<'b>)> = Vec::with_capacity(r.faces.len());
    let mut rest: &'b mut [u8] = buf;
    // The classes of the round, in its order (ascending), each borrowed once.
    let mut wanted = r.slices.iter().peekable();
    for (c, (cp, kept)) in classes.iter().zip(kept_l0.iter_mut()).enumerate() {
        let Some(&&(_, s0, s1)) = wanted.peek().filter(|x| x.0 == c) else {
            continue;
        };
        wanted.next();
        let Some(cp) = cp.as_ref() else { continue };
        let m = s1 - s0;
        let first = per.len();
        per.extend(
            plan.classes[c].faces[s0..s1]
                .iter()
                .map(|&f| (f, Targets::default())),
        );
        let targets = &mut per[first..];
        if cp.l0_slice > 0 {
            let l0: &mut [u8] = if keep_l0 {
                &mut kept[s0 * cp.l0_slice..s1 * cp.l0_slice]
            } else {
                let (l0, tail) = std::mem::take(&mut rest).split_at_mut(m * cp.l0_slice);
                rest = tail;
                l0
            };
            for ((_, t), chunk) in targets.iter_mut().zip(l0.chunks_exact_mut(cp.l0_slice)) {
                t.corner.push(chunk);
            }
        }
        // Parts are in level order per array, after the corner level 0: the targets' order.
        for &(_, _, kind, lb) in &cp.parts {
            let (part, tail) = std::mem::take(&mut rest).split_at_mut(m * lb);
            rest = tail;
            for ((_, t), chunk) in targets.iter_mut().zip(part.chunks_exact_mut(lb)) {
                match kind {
                    ArrayKind::Corner => t.corner.push(chunk),
                    ArrayKind::Cell => t.cell.push(chunk),
                    _ => t.bordered.push(chunk),
                }
            }
        }
    }
    per.into_par_iter()
        .map(|(f, mut t)| {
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
