//! Checked little-endian decoding of untrusted bytes.
//!
//! Every read goes through `Cursor`, which knows the absolute file offset of its slice so that an
//! error can say where it happened, and which never indexes out of bounds.

use crate::error::{ContainerError, Result};

/// A bounds-checked reader over a slice that remembers its absolute offset in the file.
pub(crate) struct Cursor<'a> {
    data: &'a [u8],
    pos: usize,
    base: u64,
    what: &'static str,
}

impl<'a> Cursor<'a> {
    /// A cursor over `data`, which starts at absolute offset `base` in the file and holds `what`.
    pub(crate) fn new(data: &'a [u8], base: u64, what: &'static str) -> Self {
        Cursor {
            data,
            pos: 0,
            base,
            what,
        }
    }

    /// Absolute offset of the next byte.
    pub(crate) fn offset(&self) -> u64 {
        self.base + self.pos as u64
    }

    /// The next `n` bytes.
    pub(crate) fn bytes(&mut self, n: usize) -> Result<&'a [u8]> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.data.len());
        match end {
            Some(end) => {
                let s = &self.data[self.pos..end];
                self.pos = end;
                Ok(s)
            }
            None => Err(ContainerError::format(
                self.what,
                self.offset(),
                format!("needs {n} bytes, only {} left", self.data.len() - self.pos),
            )),
        }
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N]> {
        let b = self.bytes(N)?;
        let mut a = [0u8; N];
        a.copy_from_slice(b);
        Ok(a)
    }

    /// A `u8`.
    pub(crate) fn u8(&mut self) -> Result<u8> {
        Ok(self.array::<1>()?[0])
    }
    /// A little-endian `u16`.
    pub(crate) fn u16(&mut self) -> Result<u16> {
        Ok(u16::from_le_bytes(self.array()?))
    }
    /// A little-endian `u32`.
    pub(crate) fn u32(&mut self) -> Result<u32> {
        Ok(u32::from_le_bytes(self.array()?))
    }
    /// A little-endian `u64`.
    pub(crate) fn u64(&mut self) -> Result<u64> {
        Ok(u64::from_le_bytes(self.array()?))
    }

    /// Reads `n` bytes that the spec says MUST be zero.
    pub(crate) fn zeros(&mut self, n: usize, field: &str) -> Result<()> {
        let at = self.offset();
        let b = self.bytes(n)?;
        if let Some(i) = b.iter().position(|&x| x != 0) {
            return Err(ContainerError::format(
                self.what,
                at + i as u64,
                format!("reserved field {field} must be zero"),
            ));
        }
        Ok(())
    }
}

/// Little-endian encoding into a growing buffer.
#[derive(Default)]
pub(crate) struct Encoder {
    /// The bytes written so far.
    pub(crate) buf: Vec<u8>,
}

impl Encoder {
    pub(crate) fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    pub(crate) fn u16(&mut self, v: u16) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub(crate) fn u32(&mut self, v: u32) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub(crate) fn u64(&mut self, v: u64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub(crate) fn bytes(&mut self, v: &[u8]) {
        self.buf.extend_from_slice(v);
    }
    pub(crate) fn zeros(&mut self, n: usize) {
        self.buf.resize(self.buf.len() + n, 0);
    }
}

/// The CRC-32 (ISO-HDLC, the one of zlib, gzip and PNG) of `data`.
pub fn crc32(data: &[u8]) -> u32 {
    crc32fast::hash(data)
}

/// Checks that the CRC-32 of `data` is `stored`, naming the checksummed structure and its
/// absolute offset on mismatch.
pub(crate) fn check_crc(
    data: &[u8],
    stored: u32,
    where_: impl Into<String>,
    offset: u64,
) -> Result<()> {
    let computed = crc32(data);
    if computed != stored {
        return Err(ContainerError::Checksum {
            where_: where_.into(),
            offset,
            stored,
            computed,
        });
    }
    Ok(())
}

/// Checked `a + b` for file offsets, with an error naming the structure.
pub(crate) fn add(a: u64, b: u64, what: &str, at: u64) -> Result<u64> {
    a.checked_add(b)
        .ok_or_else(|| ContainerError::format(what, at, "offset + length overflows 64 bits"))
}

/// Checked `a * b` for sizes, with an error naming the structure.
pub(crate) fn mul(a: u64, b: u64, what: &str, at: u64) -> Result<u64> {
    a.checked_mul(b)
        .ok_or_else(|| ContainerError::format(what, at, "size overflows 64 bits"))
}
