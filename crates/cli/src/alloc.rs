//! The binary's allocator: the system's, asking the kernel to back large
//! blocks with transparent huge pages (Linux).

/// The binary's allocator: the system's, asking the kernel to back large
/// blocks with transparent huge pages.
///
/// A million-light frame allocates several hundred megabytes once (the
/// lights, their records, the G-buffer, the lists, the image), and on a
/// fresh process every 4 KiB page of it costs a page fault on first touch:
/// about a third of the host's time on a 1080p frame with a million lights
/// (docs/performance.md). Most kernels leave huge pages to `madvise`
/// (`/sys/kernel/mm/transparent_hugepage/enabled` = `madvise`), so blocks
/// of 4 MiB and more are advised `MADV_HUGEPAGE`, and fault 2 MiB at a
/// time. Nothing else changes: the memory comes from and goes back to the
/// system allocator, and where the advice is refused it is only advice.
#[cfg(target_os = "linux")]
mod huge_pages {
    use std::alloc::{GlobalAlloc, Layout, System};

    /// Blocks this large or larger are advised.
    const ADVISED_BYTES: usize = 4 << 20;

    pub struct HugePages;

    /// Advises the whole pages of `[ptr, ptr + size)`.
    fn advise(ptr: *mut u8, size: usize) {
        if ptr.is_null() || size < ADVISED_BYTES {
            return;
        }
        const PAGE: usize = 4096;
        let start = (ptr as usize).next_multiple_of(PAGE);
        let end = (ptr as usize + size) / PAGE * PAGE;
        if end > start {
            // SAFETY: the range lies inside a block the system allocator
            // just handed out, page-aligned; MADV_HUGEPAGE changes how
            // its pages are backed, never their contents.
            unsafe {
                libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
            }
        }
    }

    // SAFETY: every block comes from `System` and goes back to it with the
    // layout it was made with; the advice neither moves nor frees memory.
    unsafe impl GlobalAlloc for HugePages {
        unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
            // SAFETY: the caller's contract, passed on.
            let ptr = unsafe { System.alloc(layout) };
            advise(ptr, layout.size());
            ptr
        }

        unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
            // SAFETY: as above.
            let ptr = unsafe { System.alloc_zeroed(layout) };
            advise(ptr, layout.size());
            ptr
        }

        unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
            // SAFETY: as above.
            unsafe { System.dealloc(ptr, layout) }
        }

        unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
            // SAFETY: as above.
            let ptr = unsafe { System.realloc(ptr, layout, new_size) };
            advise(ptr, new_size);
            ptr
        }
    }

    #[global_allocator]
    static ALLOCATOR: HugePages = HugePages;
}
