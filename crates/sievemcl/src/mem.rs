//! Memory advice for the large look-up tables, and the cache size they are compared with.
//!
//! The observation model reads its tables (the likelihood field's term table, tens of
//! megabytes on a building map) at points scattered over the scan: with 4 KiB pages the reads
//! of one update touch thousands of pages, more than the TLB holds, and a page walk precedes
//! many of them. On Linux, where transparent huge pages are often left to `madvise` only, the
//! tables ask for 2 MiB pages. The advice changes no value read; where it is refused (another
//! OS, THP disabled, an allocation already touched), the table works as before.

/// Advises the kernel to back the unused capacity of `v` with huge pages. Call it on a
/// freshly reserved `Vec` (`with_capacity`), before the table is written: pages faulted in
/// after the advice can be huge pages; pages already touched stay as they are.
pub(crate) fn advise_huge_pages<T>(v: &mut Vec<T>) {
    let spare = v.spare_capacity_mut();
    advise(spare.as_mut_ptr() as usize, std::mem::size_of_val(spare));
}

/// A table of `len` default values for huge pages. For integers and floats (default 0) `vec!`
/// takes zeroed memory from the allocator, which a large block gets from the system as fresh
/// pages zeroed when first touched, with no pass of its own over them; the advice comes before
/// any is touched. Where the allocator hands back memory already touched (a small or reused
/// block), the advice changes nothing.
pub(crate) fn zeroed_for_huge_pages<T: Clone + Default>(len: usize) -> Vec<T> {
    let mut v = vec![T::default(); len];
    advise(v.as_mut_ptr() as usize, std::mem::size_of_val(v.as_slice()));
    v
}

/// Only the whole 2 MiB extents inside `[start, start + bytes)` are advised. A no-op off Linux
/// and under 4 MiB.
fn advise(start: usize, bytes: usize) {
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        if bytes < 2 * HUGE {
            return;
        }
        let first = start.next_multiple_of(HUGE);
        let last = (start + bytes) / HUGE * HUGE;
        if last > first {
            // SAFETY: [first, last) lies inside an allocation the caller holds for the call;
            // `madvise` with MADV_HUGEPAGE only changes how the kernel backs those pages, never
            // their contents or the mapping's validity. Its result is advisory: ignored.
            unsafe {
                libc::madvise(first as *mut libc::c_void, last - first, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (start, bytes);
}

/// The size of one core's L2 cache [bytes], as the OS reports it (`sysconf` on Linux); 1 MiB
/// where it does not.
pub(crate) fn l2_cache_bytes() -> usize {
    static L2: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *L2.get_or_init(|| {
        #[cfg(target_os = "linux")]
        {
            // SAFETY: sysconf reads a system value and has no preconditions.
            let n = unsafe { libc::sysconf(libc::_SC_LEVEL2_CACHE_SIZE) };
            if n > 0 {
                return n as usize;
            }
        }
        1 << 20
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn l2_cache_size_is_a_plausible_size() {
        let b = super::l2_cache_bytes();
        assert!((64 << 10..=1 << 30).contains(&b), "{b} bytes");
    }
}
