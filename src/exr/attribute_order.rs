//! A header's own attributes in name order. The `exr` crate writes a
//! header's custom attributes (vkshade's version, device, scene, ...) last,
//! from a `HashMap` whose order changes from process to process, so two
//! renders of one frame made files with the same pixels and different
//! bytes. [`InNameOrder`] passes everything through but that last run of
//! attributes, which it puts in name order as the header goes by: the
//! same image and attributes make the same file, byte for byte.

use std::io::{Seek, SeekFrom, Write};

/// A writer of one single-part EXR file that puts the header's run of
/// `names` (attributes written after every other) in name order.
pub(super) struct InNameOrder<W> {
    inner: W,
    names: Vec<Vec<u8>>,
    /// The file's first bytes, held until the header ends; `None` once
    /// they have gone on.
    held: Option<Vec<u8>>,
}

impl<W: Write> InNameOrder<W> {
    pub fn new(inner: W, names: Vec<Vec<u8>>) -> InNameOrder<W> {
        InNameOrder {
            inner,
            names,
            held: Some(Vec::new()),
        }
    }

    /// Writes what is held, in name order if the header is whole (else as
    /// it came).
    fn release(&mut self) -> std::io::Result<()> {
        if let Some(mut held) = self.held.take() {
            if let Some(end) = header_end(&held) {
                sort_run(&mut held[..end], &self.names);
            }
            self.inner.write_all(&held)?;
        }
        Ok(())
    }
}

impl<W: Write> Write for InNameOrder<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let Some(held) = &mut self.held else {
            return self.inner.write(buf);
        };
        held.extend_from_slice(buf);
        if header_end(held).is_some() || !single_part(held) {
            self.release()?;
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.release()?;
        self.inner.flush()
    }
}

impl<W: Write + Seek> Seek for InNameOrder<W> {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.release()?;
        self.inner.seek(pos)
    }
}

/// Whether the bytes so far may be a single-part file's start: the magic
/// number and a version without the multi-part bit (or too few to tell).
fn single_part(bytes: &[u8]) -> bool {
    const MAGIC: [u8; 4] = [0x76, 0x2f, 0x31, 0x01];
    const MULTIPART: u32 = 0x1000;
    if bytes.len() < 8 {
        return bytes.iter().zip(MAGIC).all(|(a, b)| *a == b);
    }
    let version = u32::from_le_bytes(bytes[4..8].try_into().expect("four bytes"));
    bytes[..4] == MAGIC && version & MULTIPART == 0
}

/// One attribute of a header: where it lies and its name.
struct Span {
    range: std::ops::Range<usize>,
    name: std::ops::Range<usize>,
}

/// The attributes of the single-part header at the start of `bytes`, and
/// where it ends (past its closing zero byte), once all of it is there.
fn attributes(bytes: &[u8]) -> Option<(Vec<Span>, usize)> {
    if !single_part(bytes) || bytes.len() < 8 {
        return None;
    }
    let mut spans = Vec::new();
    let mut at = 8;
    // A zero-terminated string from `from`: its range, without the zero.
    let string = |from: usize| -> Option<std::ops::Range<usize>> {
        let len = bytes.get(from..)?.iter().position(|&b| b == 0)?;
        Some(from..from + len)
    };
    loop {
        if *bytes.get(at)? == 0 {
            return Some((spans, at + 1));
        }
        let name = string(at)?;
        let kind = string(name.end + 1)?;
        let size_at = kind.end + 1;
        let size = i32::from_le_bytes(bytes.get(size_at..size_at + 4)?.try_into().ok()?);
        let end = size_at + 4 + usize::try_from(size).ok()?;
        if end > bytes.len() {
            return None;
        }
        spans.push(Span {
            range: at..end,
            name,
        });
        at = end;
    }
}

/// Where the header at the start of `bytes` ends, once all of it is there.
fn header_end(bytes: &[u8]) -> Option<usize> {
    attributes(bytes).map(|(_, end)| end)
}

/// Puts the header's last run of attributes named in `names` in name
/// order, in place (the header keeps its length).
fn sort_run(header: &mut [u8], names: &[Vec<u8>]) {
    let Some((spans, _)) = attributes(header) else {
        return;
    };
    let named = |s: &Span| names.iter().any(|n| n[..] == header[s.name.clone()]);
    let first = spans.len() - spans.iter().rev().take_while(|s| named(s)).count();
    let run = &spans[first..];
    let Some(start) = run.first().map(|s| s.range.start) else {
        return;
    };
    let mut order: Vec<&Span> = run.iter().collect();
    order.sort_by(|a, b| header[a.name.clone()].cmp(&header[b.name.clone()]));
    let sorted: Vec<u8> = order
        .iter()
        .flat_map(|s| header[s.range.clone()].iter().copied())
        .collect();
    header[start..start + sorted.len()].copy_from_slice(&sorted);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A header of `attributes` (name, type, value), closed.
    fn header(attributes: &[(&str, &str, &[u8])]) -> Vec<u8> {
        let mut out = vec![0x76, 0x2f, 0x31, 0x01, 2, 0, 0, 0];
        for (name, kind, value) in attributes {
            out.extend_from_slice(name.as_bytes());
            out.push(0);
            out.extend_from_slice(kind.as_bytes());
            out.push(0);
            out.extend_from_slice(&(value.len() as i32).to_le_bytes());
            out.extend_from_slice(value);
        }
        out.push(0);
        out
    }

    /// Only the last run of the named attributes is sorted, whatever
    /// pieces the bytes arrive in; what follows the header passes as it is.
    #[test]
    fn the_last_run_of_named_attributes_goes_in_name_order() {
        let names: Vec<Vec<u8>> = ["zeta", "alpha", "mid"]
            .iter()
            .map(|n| n.as_bytes().to_vec())
            .collect();
        let given = header(&[
            ("mid", "string", b"m"),
            ("channels", "chlist", &[1, 2, 3]),
            ("zeta", "string", b"last"),
            ("alpha", "double", &[0; 8]),
            ("mid", "string", b"m"),
        ]);
        let want = header(&[
            ("mid", "string", b"m"),
            ("channels", "chlist", &[1, 2, 3]),
            ("alpha", "double", &[0; 8]),
            ("mid", "string", b"m"),
            ("zeta", "string", b"last"),
        ]);
        let tail = [9u8, 8, 7, 6, 5];
        for piece in [1, 3, 7, 1000] {
            let mut out = Vec::new();
            let mut w = InNameOrder::new(&mut out, names.clone());
            for chunk in given
                .iter()
                .chain(&tail)
                .copied()
                .collect::<Vec<_>>()
                .chunks(piece)
            {
                w.write_all(chunk).unwrap();
            }
            w.flush().unwrap();
            assert_eq!(out[..want.len()], want[..], "pieces of {piece}");
            assert_eq!(out[want.len()..], tail, "pieces of {piece}");
        }
    }

    /// What is not a single-part header, or not a whole one, passes as it
    /// came.
    #[test]
    fn anything_else_passes_unchanged() {
        let names = vec![b"b".to_vec(), b"a".to_vec()];
        let whole = header(&[("b", "string", b"1"), ("a", "string", b"2")]);
        let mut multipart = whole.clone();
        multipart[5] |= 0x10;
        let cut = whole[..whole.len() - 3].to_vec();
        for bytes in [multipart, cut, b"not an exr file".to_vec()] {
            let mut out = Vec::new();
            let mut w = InNameOrder::new(&mut out, names.clone());
            w.write_all(&bytes).unwrap();
            w.flush().unwrap();
            assert_eq!(out, bytes);
        }
    }
}
