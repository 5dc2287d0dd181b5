//! The LAS header, VLRs, EVLRs and the LAZ chunk table, read and checked by us against the
//! bytes the file really has.
//!
//! The `las` and `laz` crates trust the counts a header states: a LAZ chunk table claiming
//! 2³¹ − 1 chunks made the decoder allocate 32 GiB and abort the process. So every count and
//! offset is checked here, before any dependency sees the file, and the record-buffer paths
//! work from this parse alone.

use crate::{Error, ErrorKind, Result};
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

/// Bytes of a VLR header and of an EVLR header.
pub(crate) const VLR_HEADER: u64 = 54;
pub(crate) const EVLR_HEADER: u64 = 60;
/// Where the fields patched in an output header live (byte offsets in every version).
pub(crate) const AT_OFFSET_TO_POINTS: usize = 96;
pub(crate) const AT_NUMBER_OF_VLRS: usize = 100;
pub(crate) const AT_POINT_FORMAT: usize = 104;
pub(crate) const AT_SCALE: usize = 131;
pub(crate) const AT_OFFSET: usize = 155;
pub(crate) const AT_BOUNDS: usize = 179;
pub(crate) const AT_EVLR_START: usize = 235;
pub(crate) const AT_NUMBER_OF_EVLRS: usize = 243;
/// LAS 1.3+: the start of the waveform data packet record (an EVLR), 0 if none.
pub(crate) const AT_WAVEFORM: usize = 227;

/// The user id and record id of the laszip VLR.
const LASZIP_USER: &[u8] = b"laszip encoded";
const LASZIP_RECORD: u16 = 22204;
/// COPC's records (copc.io, "COPC Specification 1.0"): the info VLR (record 1, the octree's
/// cube and the hierarchy's offset) and the hierarchy EVLR (record 1000, the byte offset of
/// every octree node's chunk).
const COPC_USER: &[u8] = b"copc";
const COPC_INFO_RECORD: u16 = 1;
const COPC_HIERARCHY_RECORD: u16 = 1000;

/// One variable-length record: where its payload is and what it is.
#[derive(Debug, Clone)]
pub(crate) struct Vlr {
    /// Byte offset of the record header in the file.
    pub(crate) at: u64,
    /// Header plus payload bytes.
    pub(crate) total: u64,
    pub(crate) user: [u8; 16],
    pub(crate) record: u16,
}

impl Vlr {
    pub(crate) fn is_laszip(&self) -> bool {
        user_is(&self.user, LASZIP_USER) && self.record == LASZIP_RECORD
    }

    /// COPC's info VLR or hierarchy EVLR. Both describe the input's octree: which cube each
    /// chunk covers and where it starts in the file. Moved points leave their cubes and
    /// recompressed chunks move, so a carried copy would send a COPC reader to wrong bytes.
    pub(crate) fn is_copc(&self) -> bool {
        user_is(&self.user, COPC_USER)
            && (self.record == COPC_INFO_RECORD || self.record == COPC_HIERARCHY_RECORD)
    }
}

fn user_is(user: &[u8; 16], name: &[u8]) -> bool {
    let end = user.iter().position(|&b| b == 0).unwrap_or(16);
    &user[..end] == name
}

/// A LAS/LAZ file's layout, every count and offset checked against the file's length.
#[derive(Debug, Clone)]
pub(crate) struct Layout {
    /// The public header block as stored (`header_size` bytes).
    pub(crate) header: Vec<u8>,
    pub(crate) file_len: u64,
    pub(crate) version: (u8, u8),
    pub(crate) offset_to_points: u64,
    /// The point format number without the compression bits.
    pub(crate) format: u8,
    pub(crate) compressed: bool,
    pub(crate) record_len: u16,
    pub(crate) points: u64,
    pub(crate) scale: [f64; 3],
    pub(crate) offset: [f64; 3],
    /// Header bounds (min, max), as stated (possibly stale).
    pub(crate) min: [f64; 3],
    pub(crate) max: [f64; 3],
    pub(crate) vlrs: Vec<Vlr>,
    pub(crate) evlrs: Vec<Vlr>,
    /// First byte after the point records (EVLRs or the end of the file).
    pub(crate) end_of_points: u64,
}

fn bad(msg: String) -> Error {
    Error::new(ErrorKind::Parse, msg)
}

fn u16_at(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}
fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap_or([0; 4]))
}
fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().unwrap_or([0; 8]))
}
fn f64_at(b: &[u8], at: usize) -> f64 {
    f64::from_le_bytes(b[at..at + 8].try_into().unwrap_or([0; 8]))
}

/// Reads exactly `buf.len()` bytes at `at`.
pub(crate) fn read_at(f: &mut File, at: u64, buf: &mut [u8]) -> Result<()> {
    f.seek(SeekFrom::Start(at))
        .and_then(|_| f.read_exact(buf))
        .map_err(|e| Error::io(format!("reading {} bytes at byte {at}", buf.len()), e))
}

/// The smallest record length each point format (0–10) allows.
fn min_record_len(format: u8) -> Option<u16> {
    Some(match format {
        0 => 20,
        1 => 28,
        2 => 26,
        3 => 34,
        4 => 57,
        5 => 63,
        6 => 30,
        7 => 36,
        8 => 38,
        9 => 59,
        10 => 67,
        _ => return None,
    })
}

impl Layout {
    /// Opens and checks `path`.
    pub(crate) fn open(path: &Path) -> Result<(Self, File)> {
        let mut f = File::open(path).map_err(|e| Error::io("opening", e))?;
        let l = Self::read(&mut f)?;
        Ok((l, f))
    }

    /// Reads and checks the header, the VLR and EVLR directories and, for LAZ, the chunk
    /// table's position and count.
    pub(crate) fn read(f: &mut File) -> Result<Self> {
        let file_len = f.metadata().map_err(|e| Error::io("reading the file size", e))?.len();
        if file_len < 227 {
            return Err(bad(format!("{file_len} bytes is shorter than a LAS header (227 bytes)")));
        }
        let mut head = vec![0u8; 227];
        read_at(f, 0, &mut head)?;
        if &head[..4] != b"LASF" {
            return Err(bad("byte 0: no LAS signature \"LASF\"; not a LAS/LAZ file".into()));
        }
        let version = (head[24], head[25]);
        if version.0 != 1 || version.1 > 4 {
            return Err(Error::new(
                ErrorKind::Unsupported,
                format!("byte 24: LAS version {}.{}; expected 1.0–1.4", version.0, version.1),
            ));
        }
        let header_size = u64::from(u16_at(&head, 94));
        let min_header = match version.1 {
            0..=2 => 227,
            3 => 235,
            _ => 375,
        };
        if header_size < min_header || header_size > file_len {
            return Err(bad(format!(
                "byte 94: header size {header_size}; LAS {}.{} needs at least {min_header} and \
                 the file has {file_len} bytes",
                version.0, version.1
            )));
        }
        let mut header = vec![0u8; header_size as usize];
        read_at(f, 0, &mut header)?;
        let offset_to_points = u64::from(u32_at(&header, AT_OFFSET_TO_POINTS));
        if offset_to_points < header_size || offset_to_points > file_len {
            return Err(bad(format!(
                "byte 96: offset to point data {offset_to_points} lies outside [{header_size}, \
                 {file_len}] (header size, file length)"
            )));
        }
        let format_byte = header[AT_POINT_FORMAT];
        // LAZ marks compression with bit 7 (and laszip also sets bit 6).
        let compressed = format_byte & 0x80 != 0;
        let format = format_byte & 0x3f;
        let Some(min_len) = min_record_len(format) else {
            return Err(Error::new(
                ErrorKind::Unsupported,
                format!("byte 104: point data format {format}; expected 0–10"),
            ));
        };
        let record_len = u16_at(&header, 105);
        if record_len < min_len {
            return Err(bad(format!(
                "byte 105: point record length {record_len}; point format {format} needs at \
                 least {min_len}"
            )));
        }
        let legacy = u64::from(u32_at(&header, 107));
        let points = if version.1 >= 4 {
            let n = u64_at(&header, 247);
            if n == 0 { legacy } else { n }
        } else {
            legacy
        };
        let scale = [0, 1, 2].map(|k| f64_at(&header, AT_SCALE + 8 * k));
        let offset = [0, 1, 2].map(|k| f64_at(&header, AT_OFFSET + 8 * k));
        if let Some(k) = (0..3).find(|&k| !(scale[k].is_finite() && scale[k] != 0.0)) {
            return Err(bad(format!(
                "byte {}: {} scale factor {}; expected a finite non-zero number",
                AT_SCALE + 8 * k,
                ['x', 'y', 'z'][k],
                scale[k]
            )));
        }
        if let Some(k) = (0..3).find(|&k| !offset[k].is_finite()) {
            return Err(bad(format!(
                "byte {}: {} offset {} is not finite",
                AT_OFFSET + 8 * k,
                ['x', 'y', 'z'][k],
                offset[k]
            )));
        }
        let max = [0, 2, 4].map(|k| f64_at(&header, AT_BOUNDS + 8 * k));
        let min = [1, 3, 5].map(|k| f64_at(&header, AT_BOUNDS + 8 * k));

        let n_vlrs = u64::from(u32_at(&header, AT_NUMBER_OF_VLRS));
        let mut vlrs = Vec::new();
        let mut at = header_size;
        for i in 0..n_vlrs {
            if at + VLR_HEADER > offset_to_points {
                return Err(bad(format!(
                    "byte 100: {n_vlrs} VLRs declared, but VLR {i} at byte {at} would run past \
                     the start of the point data (byte {offset_to_points})"
                )));
            }
            let mut h = [0u8; VLR_HEADER as usize];
            read_at(f, at, &mut h)?;
            let len = u64::from(u16_at(&h, 20));
            let total = VLR_HEADER + len;
            if at + total > offset_to_points {
                return Err(bad(format!(
                    "byte {}: VLR {i} payload of {len} bytes runs past the start of the point \
                     data (byte {offset_to_points})",
                    at + 20
                )));
            }
            let mut user = [0u8; 16];
            user.copy_from_slice(&h[2..18]);
            vlrs.push(Vlr { at, total, user, record: u16_at(&h, 18) });
            at += total;
        }

        let waveform = if version.1 >= 3 && header.len() >= AT_WAVEFORM + 8 {
            u64_at(&header, AT_WAVEFORM)
        } else {
            0
        };
        let (evlr_start, n_evlrs) = if version.1 >= 4 {
            (u64_at(&header, AT_EVLR_START), u64::from(u32_at(&header, AT_NUMBER_OF_EVLRS)))
        } else if waveform != 0 {
            // LAS 1.3 keeps internal waveform data packets in one EVLR after the points, found
            // only through this pointer (LAS 1.3 R11, "Start of Waveform Data Packet Record").
            if waveform < offset_to_points || waveform > file_len {
                return Err(bad(format!(
                    "byte {AT_WAVEFORM}: start of the waveform data packet record {waveform} lies \
                     outside [{offset_to_points}, {file_len}]"
                )));
            }
            (waveform, 1)
        } else {
            (0, 0)
        };
        let mut evlrs = Vec::new();
        let mut end_of_points = file_len;
        if n_evlrs > 0 {
            if evlr_start < offset_to_points || evlr_start > file_len {
                return Err(bad(format!(
                    "byte 235: start of EVLRs {evlr_start} lies outside [{offset_to_points}, \
                     {file_len}]"
                )));
            }
            end_of_points = evlr_start;
            let mut at = evlr_start;
            for i in 0..n_evlrs {
                if at + EVLR_HEADER > file_len {
                    return Err(bad(format!(
                        "byte 243: {n_evlrs} EVLRs declared, but EVLR {i} at byte {at} would run \
                         past the end of the file ({file_len} bytes)"
                    )));
                }
                let mut h = [0u8; EVLR_HEADER as usize];
                read_at(f, at, &mut h)?;
                let len = u64_at(&h, 20);
                if len > file_len - at - EVLR_HEADER {
                    return Err(bad(format!(
                        "byte {}: EVLR {i} payload of {len} bytes runs past the end of the file \
                         ({file_len} bytes)",
                        at + 20
                    )));
                }
                let mut user = [0u8; 16];
                user.copy_from_slice(&h[2..18]);
                evlrs.push(Vlr { at, total: EVLR_HEADER + len, user, record: u16_at(&h, 18) });
                at += EVLR_HEADER + len;
            }
        }
        let l = Self {
            header,
            file_len,
            version,
            offset_to_points,
            format,
            compressed,
            record_len,
            points,
            scale,
            offset,
            min,
            max,
            vlrs,
            evlrs,
            end_of_points,
        };
        if !compressed {
            let room = l.end_of_points.saturating_sub(offset_to_points);
            let need = u128::from(points) * u128::from(record_len);
            if need > u128::from(room) {
                let at = if version.1 >= 4 && u64_at(&l.header, 247) != 0 { 247 } else { 107 };
                return Err(bad(format!(
                    "byte {at}: {points} points of {record_len} bytes need {need} bytes, but the \
                     point data (from byte {offset_to_points}) has {room}"
                )));
            }
        }
        Ok(l)
    }

    /// The laszip VLR's payload, for LAZ files.
    pub(crate) fn laszip_payload(&self, f: &mut File) -> Result<Vec<u8>> {
        let v = self.vlrs.iter().find(|v| v.is_laszip()).ok_or_else(|| {
            bad("point format says compressed (LAZ), but there is no laszip VLR".into())
        })?;
        let mut p = vec![0u8; (v.total - VLR_HEADER) as usize];
        read_at(f, v.at + VLR_HEADER, &mut p)?;
        Ok(p)
    }
}

/// Where a LAZ file's chunk table is and how many chunks it declares, checked against the
/// bytes the file has (the `laz` crate allocates the table by the declared count).
#[derive(Debug, Clone, Copy)]
pub(crate) struct ChunkTableAt {
    /// Byte offset of the table (its version and count fields).
    pub(crate) at: u64,
    pub(crate) chunks: u32,
}

/// Reads and checks the LAZ chunk-table offset (the first 8 bytes of the point data) and the
/// chunk count stored there.
pub(crate) fn check_chunk_table(l: &Layout, f: &mut File) -> Result<Option<ChunkTableAt>> {
    let start = l.offset_to_points;
    let data_end = l.end_of_points;
    if start + 8 > data_end {
        return Err(bad(format!(
            "byte {start}: LAZ point data of {} bytes is too short for the chunk-table offset",
            data_end.saturating_sub(start)
        )));
    }
    let mut b = [0u8; 8];
    read_at(f, start, &mut b)?;
    let mut table = i64::from_le_bytes(b);
    let mut where_ = start;
    if table <= start as i64 {
        // A writer that could not seek back stores the offset in the last 8 bytes instead
        // (what laszip and the `laz` crate fall back to).
        where_ = l.file_len - 8;
        read_at(f, where_, &mut b)?;
        table = i64::from_le_bytes(b);
        if table <= start as i64 {
            // No chunk table: only sequential decoding of fixed-size chunks is possible.
            return Ok(None);
        }
    }
    let table = table as u64;
    if table.saturating_add(8) > l.file_len {
        return Err(bad(format!(
            "byte {where_}: LAZ chunk table offset {table} lies past the end of the file \
             ({} bytes)",
            l.file_len
        )));
    }
    let mut h = [0u8; 8];
    read_at(f, table, &mut h)?;
    let chunks = u32::from_le_bytes([h[4], h[5], h[6], h[7]]);
    // Every chunk holds at least one point and at least one byte of compressed data.
    let bytes = table.saturating_sub(start + 8);
    let limit = bytes.min(l.points.max(1));
    if u64::from(chunks) > limit {
        return Err(bad(format!(
            "byte {}: LAZ chunk table declares {chunks} chunks, but the file has {} points in \
             {bytes} bytes of compressed data (at most {limit} chunks)",
            table + 4,
            l.points
        )));
    }
    Ok(Some(ChunkTableAt { at: table, chunks }))
}

/// Checks a LAS/LAZ file's header, records and chunk table before the `las` crate opens it.
pub(crate) fn validate(path: &Path) -> Result<Layout> {
    let (l, mut f) = Layout::open(path)?;
    if l.compressed {
        let vlr = laz::LazVlr::from_buffer(l.laszip_payload(&mut f)?)
            .map_err(|e| bad(format!("laszip VLR: {e}")))?;
        if let Some(at) = check_chunk_table(&l, &mut f)? {
            // The sequential decoder trusts the layer sizes inside each chunk too.
            let chunks = super::raw::read_chunk_table(&l, &mut f, &vlr, at)?;
            super::layers::check_chunks(&mut f, vlr.items(), &chunks)?;
        }
    }
    Ok(l)
}
