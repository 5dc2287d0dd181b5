//! The layer sizes inside a LAZ 1.4 chunk (point formats 6–10), checked before decoding.
//!
//! A "layered" chunk (LASzip item versions 3 and 4) starts with the first point stored raw,
//! then the chunk's point count (u32), then one u32 byte count per layer of every item, then
//! the layers. The `laz` decoder sizes a buffer from each count before reading it, so a
//! count of 0xFFFF_FFF0 in a 30 KB file allocated 4 GiB (found by fuzzing:
//! `fuzz/regressions/laz-layer-size-oom.laz`). The counts must add up to no more than the
//! bytes the chunk really has, which is checked here first.
//!
//! Layers per item, as the LASzip format defines them: the point (`Point14`) has nine
//! (channel/returns/XY, Z, classification, flags, intensity, scan angle, user data, point
//! source, GPS time); RGB one; RGB+NIR two; a wave packet one; extra bytes one per byte.

use super::header::read_at;
use crate::{Error, ErrorKind, Result};
use laz::laszip::ChunkTableEntry;
use laz::{LazItem, LazItemType};
use std::fs::File;

/// Layers a layered item stores, `None` for the sequential (version 1–2) items.
fn layers(item: &LazItem) -> Option<usize> {
    if item.version() < 3 {
        return None;
    }
    Some(match item.item_type() {
        LazItemType::Point14 => 9,
        LazItemType::RGB14 | LazItemType::WavePacket14 => 1,
        LazItemType::RGBNIR14 => 2,
        LazItemType::Byte14(n) => usize::from(n),
        _ => return None,
    })
}

/// Bytes from a chunk's start to the end of its layer directory, `None` for sequential items
/// (no directory: their decoder reads the stream as it goes and allocates nothing by count).
fn directory_len(items: &[LazItem]) -> Option<(usize, usize)> {
    let mut n_layers = 0usize;
    for item in items {
        n_layers += layers(item)?;
    }
    let first_point: usize = items.iter().map(|i| usize::from(i.size())).sum();
    Some((first_point + 4 + 4 * n_layers, n_layers))
}

/// Checks the layer directory of every chunk (file offset, table entry) before any is
/// decoded: one small read per chunk.
pub(crate) fn check_chunks(
    f: &mut File,
    items: &[LazItem],
    chunks: &[(u64, ChunkTableEntry)],
) -> Result<()> {
    let Some((len, _)) = directory_len(items) else { return Ok(()) };
    let mut buf = vec![0u8; len];
    for &(at, e) in chunks {
        let n = (len as u64).min(e.byte_count) as usize;
        read_at(f, at, &mut buf[..n])?;
        check_chunk(&buf[..n], e.byte_count, items, at)?;
    }
    Ok(())
}

/// Checks the layer directory at the start of one compressed chunk of `chunk_len` bytes that
/// starts at byte `at` of the file; `chunk` holds at least its first bytes.
pub(crate) fn check_chunk(chunk: &[u8], chunk_len: u64, items: &[LazItem], at: u64) -> Result<()> {
    let Some((data, n_layers)) = directory_len(items) else { return Ok(()) };
    let directory = data - 4 * n_layers;
    let bad = |msg: String| Error::new(ErrorKind::Parse, msg);
    if chunk.len() < data || chunk_len < data as u64 {
        return Err(bad(format!(
            "byte {at}: LAZ chunk of {} bytes is too short for its first point and the sizes of \
             its {n_layers} layers ({data} bytes)",
            chunk_len.min(chunk.len() as u64)
        )));
    }
    let mut total = 0u64;
    for (k, b) in chunk[directory..data].chunks_exact(4).enumerate() {
        let size = u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
        total += u64::from(size);
        if total > chunk_len - data as u64 {
            return Err(bad(format!(
                "byte {}: LAZ layer {k} of the chunk at byte {at} claims {size} bytes, but the \
                 chunk's layers have {} bytes in all",
                at + (directory + 4 * k) as u64,
                chunk_len - data as u64
            )));
        }
    }
    Ok(())
}

/// The chunks of a layered LAZ stream that has no chunk table, found by walking it from the
/// first chunk (at `start`, after the table offset): each chunk states its point count and
/// the byte count of every layer, so its length is its directory plus their sum, and the
/// next chunk begins there. Each directory is checked like a table's chunk
/// ([`check_chunk`]) against the bytes left before `end`. `None` for sequential items, whose
/// chunks do not state their length. The chunks must hold the header's `points`.
pub(crate) fn walk_chunks(
    f: &mut File,
    items: &[LazItem],
    start: u64,
    end: u64,
    points: u64,
) -> Result<Option<Vec<(u64, ChunkTableEntry)>>> {
    let Some((len, n_layers)) = directory_len(items) else { return Ok(None) };
    let count_at = len - 4 - 4 * n_layers;
    let mut buf = vec![0u8; len];
    let (mut at, mut left, mut out) = (start, points, Vec::new());
    while left > 0 {
        let room = end.saturating_sub(at);
        let n = (len as u64).min(room) as usize;
        read_at(f, at, &mut buf[..n])?;
        check_chunk(&buf[..n], room, items, at)?;
        let word = |i: usize| u32::from_le_bytes(buf[i..i + 4].try_into().unwrap_or([0; 4]));
        let count = u64::from(word(count_at));
        if count == 0 || count > left {
            return Err(Error::new(
                ErrorKind::Parse,
                format!(
                    "byte {}: LAZ chunk at byte {at} holds {count} points, but {left} of the \
                     header's {points} remain",
                    at + count_at as u64
                ),
            ));
        }
        let layers: u64 = (0..n_layers).map(|k| u64::from(word(count_at + 4 + 4 * k))).sum();
        let byte_count = len as u64 + layers;
        out.push((at, ChunkTableEntry { point_count: count, byte_count }));
        at += byte_count;
        left -= count;
    }
    Ok(Some(out))
}

#[cfg(test)]
mod tests {
    use super::*;
    use laz::LazItemRecordBuilder;

    fn items_fmt6() -> Vec<LazItem> {
        LazItemRecordBuilder::default_for_point_format_id(6, 0).unwrap()
    }

    fn chunk(sizes: &[u32], payload: usize) -> Vec<u8> {
        let mut c = vec![0u8; 30 + 4];
        for s in sizes {
            c.extend_from_slice(&s.to_le_bytes());
        }
        c.resize(c.len() + payload, 0);
        c
    }

    #[test]
    fn layer_sizes_within_the_chunk_pass_and_a_lying_one_names_its_byte() {
        let items = items_fmt6();
        assert!(
            {
                let c = chunk(&[3, 0, 0, 0, 0, 0, 0, 0, 2], 5);
                check_chunk(&c, c.len() as u64, &items, 100)
            }
            .is_ok()
        );
        let c = chunk(&[3, 0xFFFF_FFF0, 0, 0, 0, 0, 0, 0, 0], 5);
        let e = check_chunk(&c, c.len() as u64, &items, 100).unwrap_err().to_string();
        // Layer 1's count sits after the 30-byte first point, the u32 count and layer 0's.
        assert!(e.contains("byte 138") && e.contains("4294967280"), "{e}");
        let e = check_chunk(&[0u8; 20], 20, &items, 7).unwrap_err().to_string();
        assert!(e.contains("byte 7") && e.contains("too short"), "{e}");
    }

    #[test]
    fn sequential_items_are_not_layered() {
        let items = LazItemRecordBuilder::default_for_point_format_id(3, 0).unwrap();
        assert!(check_chunk(&[0u8; 4], 4, &items, 0).is_ok());
    }
}
