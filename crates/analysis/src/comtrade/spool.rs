//! The spool of [`super::ComtradeWriter`]: its rows as raw `f64` until `finish`, in memory and,
//! beyond [`SPOOL_MEM_VALUES`], in a temporary file read back a block of rows at a time. Knows
//! nothing of the COMTRADE encodings: it stores and replays rows.

use crate::error::{Error, Result};
use std::fs::File;
use std::io::{BufReader, Read, Seek, Write};
use std::path::Path;

/// The spool is kept in memory up to this many `f64` values (1 MiB).
pub(crate) const SPOOL_MEM_VALUES: usize = 1 << 17;
/// Beyond that, values go to the spool file this many at a time (1 MiB), and the `.dat` is encoded
/// from blocks of rows of about this many values.
pub(crate) const SPOOL_CHUNK_VALUES: usize = 1 << 17;

/// The rows of a [`ComtradeWriter`] until `finish`: raw `f64`, time first, in memory and, past
/// [`SPOOL_MEM_VALUES`], the older ones in a temporary file.
pub(crate) struct Spool {
    /// The values not in the file (all of them while the spool is small).
    pub(crate) mem: Vec<f64>,
    /// The spool file, once the rows outgrew the memory, and the number of values in it.
    pub(crate) file: Option<(File, usize)>,
    /// Conversion buffer for the file writes.
    bytes: Vec<u8>,
    /// Values kept in memory before the first spill ([`SPOOL_MEM_VALUES`]; smaller in tests).
    pub(crate) mem_limit: usize,
}

impl Spool {
    pub(crate) fn new() -> Self {
        Spool {
            mem: Vec::new(),
            file: None,
            bytes: Vec::new(),
            mem_limit: SPOOL_MEM_VALUES,
        }
    }

    pub(crate) fn push(&mut self, t: f64, values: &[f64], path: &Path) -> std::io::Result<()> {
        self.mem.push(t);
        self.mem.extend_from_slice(values);
        let limit = if self.file.is_some() {
            SPOOL_CHUNK_VALUES
        } else {
            self.mem_limit
        };
        if self.mem.len() >= limit {
            self.spill(path)?;
        }
        Ok(())
    }

    /// Move the values in memory to the spool file (created at `path` the first time).
    fn spill(&mut self, path: &Path) -> std::io::Result<()> {
        if self.file.is_none() {
            let f = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(true)
                .open(path)?;
            self.file = Some((f, 0));
        }
        let Some((f, n)) = self.file.as_mut() else {
            return Ok(());
        };
        for chunk in self.mem.chunks(SPOOL_CHUNK_VALUES) {
            self.bytes.clear();
            for v in chunk {
                self.bytes.extend_from_slice(&v.to_le_bytes());
            }
            f.write_all(&self.bytes)?;
        }
        *n += self.mem.len();
        self.mem.clear();
        self.mem.shrink_to(SPOOL_CHUNK_VALUES + 4096);
        Ok(())
    }

    /// Call `each` with the rows in the spool file (if any) in order, in blocks of `block` values
    /// (whole rows); the rows in memory follow them, in `self.mem`.
    pub(crate) fn for_each_file_block(
        &mut self,
        block: usize,
        mut each: impl FnMut(&[f64]) -> Result<()>,
        err: impl Fn(std::io::Error) -> Error,
    ) -> Result<()> {
        if let Some((f, n)) = self.file.as_mut() {
            f.rewind().map_err(&err)?;
            let mut rd = BufReader::with_capacity(1 << 16, &*f);
            let mut vals = Vec::with_capacity(block);
            let mut left = *n;
            while left > 0 {
                let k = left.min(block);
                self.bytes.resize(8 * k, 0);
                rd.read_exact(&mut self.bytes).map_err(&err)?;
                vals.clear();
                vals.extend(
                    self.bytes
                        .chunks_exact(8)
                        .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes"))),
                );
                each(&vals)?;
                left -= k;
            }
        }
        Ok(())
    }
}
