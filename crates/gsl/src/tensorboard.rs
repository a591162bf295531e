//! TensorBoard event files beside `metrics.csv`: every training phase writes
//! `tb/events.out.tfevents.<update>.gsl` with the CSV's scalars under the names SB3 and CleanRL
//! use (`rollout/ep_rew_mean`, `train/approx_kl`, …).
//!
//! Written by hand because the format is small and fixed and no maintained crate writes it
//! without pulling in a protobuf toolchain: TFRecord framing (length, masked CRC-32C of the
//! length, payload, masked CRC-32C of the payload) around `Event` protos holding `Summary`
//! scalars, encoded directly (four fields in all).
//!
//! `metrics.csv` is the source of truth. A phase that starts or resumes writes a fresh event
//! file from the CSV rows it keeps (and removes the older files), then appends one event per
//! update, so a resumed run never shows a step twice.

use anyhow::{Context, Result};
use gsl_rl::UpdateStats;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::pipeline::layout::{tb_event_file, TB_DIR, TB_EVENT_PREFIX as FILE_PREFIX};

/// One update's scalars under the names SB3 and CleanRL log them as, in metrics.csv's column
/// order; the event's step is `steps`. An update without a finished episode (an empty CSV
/// cell) has no return or success scalar; `epochs_run` is not shown.
fn scalars(s: &UpdateStats) -> Vec<(&'static str, f32)> {
    let mut out = vec![("train/n_updates", s.update as f32), ("rollout/episodes", s.episodes as f32)];
    out.extend(s.mean_return.map(|v| ("rollout/ep_rew_mean", v as f32)));
    out.extend(s.success_rate.map(|v| ("rollout/success_rate", v as f32)));
    out.extend([
        ("train/policy_gradient_loss", s.pg_loss as f32),
        ("train/value_loss", s.v_loss as f32),
        ("train/entropy", s.entropy as f32),
        ("train/approx_kl", s.approx_kl as f32),
        ("train/clip_fraction", s.clip_frac as f32),
        ("train/explained_variance", s.explained_variance as f32),
        ("train/learning_rate", s.learning_rate as f32),
        ("time/fps", s.samples_per_second as f32),
    ]);
    out
}

fn masked_crc(bytes: &[u8]) -> u32 {
    let crc = crc32c::crc32c(bytes);
    crc.rotate_right(15).wrapping_add(0xa282_ead8)
}

/// One TFRecord: length, its masked CRC, the payload, its masked CRC.
fn record(payload: &[u8]) -> Vec<u8> {
    let len = (payload.len() as u64).to_le_bytes();
    let mut out = Vec::with_capacity(payload.len() + 16);
    out.extend_from_slice(&len);
    out.extend_from_slice(&masked_crc(&len).to_le_bytes());
    out.extend_from_slice(payload);
    out.extend_from_slice(&masked_crc(payload).to_le_bytes());
    out
}

fn varint(mut v: u64, out: &mut Vec<u8>) {
    while v >= 0x80 {
        out.push((v as u8 & 0x7f) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

/// A length-delimited field (wire type 2).
fn bytes_field(field: u32, bytes: &[u8], out: &mut Vec<u8>) {
    varint(u64::from(field << 3 | 2), out);
    varint(bytes.len() as u64, out);
    out.extend_from_slice(bytes);
}

/// `Event { wall_time = 1 (double), step = 2 (int64), file_version = 3 | summary = 5 }`.
fn event(wall_time: f64, step: u64, body: impl FnOnce(&mut Vec<u8>)) -> Vec<u8> {
    let mut e = Vec::new();
    e.push(1 << 3 | 1);
    e.extend_from_slice(&wall_time.to_le_bytes());
    e.push(2 << 3);
    varint(step, &mut e);
    body(&mut e);
    e
}

fn version_event(wall_time: f64) -> Vec<u8> {
    event(wall_time, 0, |e| bytes_field(3, b"brain.Event:2", e))
}

/// `Summary { repeated Value value = 1 }`, `Value { tag = 1, simple_value = 2 (float) }`.
fn scalars_event(wall_time: f64, step: u64, scalars: &[(&str, f32)]) -> Vec<u8> {
    let mut summary = Vec::new();
    for (tag, v) in scalars {
        let mut value = Vec::new();
        bytes_field(1, tag.as_bytes(), &mut value);
        value.push(2 << 3 | 5);
        value.extend_from_slice(&v.to_le_bytes());
        bytes_field(1, &value, &mut summary);
    }
    event(wall_time, step, |e| bytes_field(5, &summary, e))
}

fn now() -> f64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64())
}

/// Appends a phase's events as it trains.
pub struct EventWriter {
    file: std::fs::File,
    path: PathBuf,
}

impl EventWriter {
    /// Starts `dir/tb/` afresh from `kept` (the metrics.csv rows the phase keeps), named after
    /// the last update so a resume sorts after the file it replaces; older event files there
    /// are removed.
    pub fn start(dir: &Path, kept: &[UpdateStats]) -> Result<EventWriter> {
        let tb = dir.join(TB_DIR);
        std::fs::create_dir_all(&tb).with_context(|| format!("cannot create {}", tb.display()))?;
        let t = now();
        let mut bytes = record(&version_event(t));
        for row in kept {
            bytes.extend(record(&scalars_event(t, row.steps, &scalars(row))));
        }
        let path = tb_event_file(&tb, kept.len());
        crate::fsio::write_atomic(&path, &bytes)?;
        for entry in std::fs::read_dir(&tb).with_context(|| format!("cannot read {}", tb.display()))? {
            let p = entry?.path();
            let stale = p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with(FILE_PREFIX));
            if stale && p != path {
                std::fs::remove_file(&p).with_context(|| format!("cannot remove {}", p.display()))?;
            }
        }
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .with_context(|| format!("cannot open {}", path.display()))?;
        Ok(EventWriter { file, path })
    }

    /// Appends one update (the row just written to metrics.csv).
    pub fn append(&mut self, row: &UpdateStats) -> Result<()> {
        self.file
            .write_all(&record(&scalars_event(now(), row.steps, &scalars(row))))
            .and_then(|_| self.file.flush())
            .with_context(|| format!("cannot write {}", self.path.display()))
    }
}

/// Reads the scalar events of an event file back: (step, tag, value), checking every CRC. For
/// tests and for `gsl` itself to verify what it wrote.
pub fn read_scalars(path: &Path) -> Result<Vec<(u64, String, f32)>> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut out = Vec::new();
    let mut at = 0;
    let bad = |what: &str| anyhow::anyhow!("{}: {what}", path.display());
    while at < bytes.len() {
        let head = bytes.get(at..at + 12).ok_or_else(|| bad("truncated record header"))?;
        let len = u64::from_le_bytes(head[..8].try_into().expect("8 bytes")) as usize;
        if masked_crc(&head[..8]).to_le_bytes() != head[8..12] {
            return Err(bad("length CRC mismatch"));
        }
        let payload = bytes.get(at + 12..at + 12 + len).ok_or_else(|| bad("truncated record"))?;
        let crc = bytes.get(at + 12 + len..at + 16 + len).ok_or_else(|| bad("truncated record CRC"))?;
        if masked_crc(payload).to_le_bytes() != crc {
            return Err(bad("payload CRC mismatch"));
        }
        out.extend(parse_event(payload).ok_or_else(|| bad("malformed event"))?);
        at += 16 + len;
    }
    Ok(out)
}

fn read_varint(b: &[u8], at: &mut usize) -> Option<u64> {
    let mut v = 0u64;
    for shift in (0..64).step_by(7) {
        let byte = *b.get(*at)?;
        *at += 1;
        v |= u64::from(byte & 0x7f) << shift;
        if byte < 0x80 {
            return Some(v);
        }
    }
    None
}

/// One protobuf field: (field number, wire type, its number, or its bytes for wire type 2).
type Field<'a> = (u32, u8, u64, &'a [u8]);

/// Fields of a message.
fn fields(b: &[u8]) -> Option<Vec<Field<'_>>> {
    let mut at = 0;
    let mut out = Vec::new();
    while at < b.len() {
        let key = read_varint(b, &mut at)?;
        let (field, wire) = ((key >> 3) as u32, (key & 7) as u8);
        match wire {
            0 => out.push((field, wire, read_varint(b, &mut at)?, &b[0..0])),
            1 => {
                let v = u64::from_le_bytes(b.get(at..at + 8)?.try_into().ok()?);
                at += 8;
                out.push((field, wire, v, &b[0..0]));
            }
            2 => {
                let len = read_varint(b, &mut at)? as usize;
                out.push((field, wire, 0, b.get(at..at + len)?));
                at += len;
            }
            5 => {
                let v = u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?);
                at += 4;
                out.push((field, wire, u64::from(v), &b[0..0]));
            }
            _ => return None,
        }
    }
    Some(out)
}

fn parse_event(b: &[u8]) -> Option<Vec<(u64, String, f32)>> {
    let f = fields(b)?;
    let step = f.iter().find(|x| x.0 == 2).map_or(0, |x| x.2);
    let mut out = Vec::new();
    for summary in f.iter().filter(|x| x.0 == 5) {
        for value in fields(summary.3)?.iter().filter(|x| x.0 == 1) {
            let vf = fields(value.3)?;
            let tag = String::from_utf8(vf.iter().find(|x| x.0 == 1)?.3.to_vec()).ok()?;
            let v = f32::from_bits(vf.iter().find(|x| x.0 == 2 && x.1 == 5)?.2 as u32);
            out.push((step, tag, v));
        }
    }
    Some(out)
}

/// The event files of a phase directory, oldest first.
pub fn event_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir.join(TB_DIR))
        .map(|rd| {
            rd.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with(FILE_PREFIX))
                })
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    files
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32c_and_its_mask_match_the_published_values() {
        // CRC-32C check value (RFC 3720, iSCSI): "123456789" → 0xE3069283.
        assert_eq!(crc32c::crc32c(b"123456789"), 0xE306_9283);
        // TensorFlow's mask (`crc32c.h`: `((crc >> 15) | (crc << 17)) + 0xa282ead8`) of that
        // check value, worked out by hand: 0x2507c60d + 0xa282ead8.
        assert_eq!(masked_crc(b"123456789"), 0xc78a_b0e5);
    }

    #[test]
    fn varints_as_protobuf_encodes_them() {
        let enc = |v| {
            let mut o = Vec::new();
            varint(v, &mut o);
            o
        };
        assert_eq!(enc(1), [1]);
        assert_eq!(enc(300), [0xAC, 0x02]);
        assert_eq!(enc(u64::MAX).len(), 10);
        let mut at = 0;
        assert_eq!(read_varint(&enc(123_456_789), &mut at), Some(123_456_789));
    }

    #[test]
    fn events_round_trip_and_a_resume_leaves_no_duplicate_step() {
        let dir = tempfile::tempdir().unwrap();
        let row = |u: u64| UpdateStats {
            update: u,
            steps: u * 100,
            episodes: u as usize * 2,
            mean_return: Some(-1.5),
            success_rate: None,
            pg_loss: 0.25,
            ..UpdateStats::default()
        };
        let mut w = EventWriter::start(dir.path(), &[]).unwrap();
        for u in 1..=3 {
            w.append(&row(u)).unwrap();
        }
        // A resume from update 2: the CSV keeps rows 1–2, then writes 3 and 4 again.
        let mut w = EventWriter::start(dir.path(), &[row(1), row(2)]).unwrap();
        for u in 3..=4 {
            w.append(&row(u)).unwrap();
        }
        let files = event_files(dir.path());
        assert_eq!(files.len(), 1, "{files:?}");
        let events = read_scalars(&files[0]).unwrap();
        let steps: Vec<u64> =
            events.iter().filter(|(_, t, _)| t == "train/n_updates").map(|(s, _, _)| *s).collect();
        assert_eq!(steps, [100, 200, 300, 400]);
        // No finished episode (an empty CSV cell) is no scalar; the others are all there.
        assert!(!events.iter().any(|(_, t, _)| t == "rollout/success_rate"));
        let loss: Vec<f32> =
            events.iter().filter(|(_, t, _)| t == "train/policy_gradient_loss").map(|x| x.2).collect();
        assert_eq!(loss, [0.25; 4]);
        let returns: Vec<f32> =
            events.iter().filter(|(_, t, _)| t == "rollout/ep_rew_mean").map(|x| x.2).collect();
        assert_eq!(returns, [-1.5; 4]);
        // A flipped byte is caught.
        let mut bytes = std::fs::read(&files[0]).unwrap();
        let n = bytes.len();
        bytes[n - 10] ^= 1;
        std::fs::write(&files[0], bytes).unwrap();
        assert!(read_scalars(&files[0]).unwrap_err().to_string().contains("CRC"));
    }
}
