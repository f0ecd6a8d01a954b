//! The crate's only `unsafe`: mapping a file into memory.
#![allow(unsafe_code)]

use std::fs::File;

/// A read-only memory map of a whole file.
pub(crate) struct Mapped(memmap2::Mmap);

impl Mapped {
    /// Maps `file` read-only.
    pub(crate) fn new(file: &File) -> std::io::Result<Mapped> {
        // SAFETY: memmap2 requires that the file is not modified or truncated while mapped, or
        // reads through the map may observe torn data or fault. We only ever read through the
        // map, never hand out mutable access, and our writer never modifies a file in place (it
        // writes a new file and renames it over the old one, which leaves existing maps of the
        // old inode intact). A third party truncating the file under us is outside what any
        // mapped reader can defend against; this is documented on `Container::open`.
        let map = unsafe { memmap2::Mmap::map(file)? };
        Ok(Mapped(map))
    }

    /// The mapped bytes.
    pub(crate) fn bytes(&self) -> &[u8] {
        &self.0
    }
}
