//! Feature matrices on disk: `.npy` (f32 or f64, shape [n, d], C order) and `.csv`.
//!
//! CSV: an optional header row (detected as a first row with a non-numeric cell); when the
//! header's first column is `id`, that column holds string ids. NPY: ids come from a sidecar
//! `<stem>.ids.csv` (header `id`, one row per feature row) when it exists, as `gsl features`
//! writes it; otherwise, for both formats, ids are the row numbers 0..n.

use crate::Error;
use gsl_partition::Points;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Feature rows with their variation ids.
#[derive(Debug, Clone)]
pub struct FeatureTable {
    pub ids: Vec<String>,
    pub points: Points,
}

pub fn load(path: &Path) -> Result<FeatureTable, Error> {
    match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
        Some("npy") => load_npy(path),
        Some("csv") => load_csv(path),
        _ => Err(Error::Extension { path: path.to_owned() }),
    }
}

/// The rows of the features file at `path` for these ids, in their order; an id it lacks is
/// an error.
pub fn rows_for(path: &Path, ids: &[String]) -> Result<Vec<Vec<f64>>, Error> {
    let t = load(path)?;
    ids.iter()
        .map(|id| {
            let row = t
                .ids
                .iter()
                .position(|x| x == id)
                .ok_or_else(|| Error::MissingId { path: path.to_owned(), id: id.clone() })?;
            Ok(t.points.row(row).to_vec())
        })
        .collect()
}

/// The sidecar id file of a `.npy` feature file: `feats.npy` → `feats.ids.csv`.
pub fn ids_sidecar(npy: &Path) -> PathBuf {
    npy.with_extension("ids.csv")
}

/// Largest `.npy` feature file read: 100,000 objects × 1,024 f64 features is 800 MB.
pub const MAX_FEATURE_FILE_BYTES: u64 = 1 << 30;

fn load_npy(path: &Path) -> Result<FeatureTable, Error> {
    let npy_err = |message: String| Error::Npy { path: path.to_owned(), message };
    let bytes = gsl_io::read_capped(path, MAX_FEATURE_FILE_BYTES).map_err(|e| npy_err(e.to_string()))?;
    let arr = gsl_pointcloud::npy::read(&bytes).map_err(|e| npy_err(e.to_string()))?;
    let shape = arr.shape;
    if shape.len() != 2 {
        return Err(npy_err(format!("shape {shape:?}: expected a 2-D array [n, d]")));
    }
    let (n, d) = (shape[0], shape[1]);
    let data = arr.data;
    if n == 0 {
        return Err(Error::Empty { path: path.to_owned() });
    }
    if d == 0 {
        return Err(Error::NoColumns { path: path.to_owned() });
    }
    if let Some(i) = data.iter().position(|v| !v.is_finite()) {
        return Err(Error::NonFinite {
            path: path.to_owned(),
            place: format!("element [{}, {}]", i / d, i % d),
            value: data[i].to_string(),
        });
    }
    let sidecar = ids_sidecar(path);
    let ids = if sidecar.exists() {
        let ids = load_ids(&sidecar)?;
        if ids.len() != n {
            return Err(Error::IdCount { path: sidecar, got: ids.len(), expected: n });
        }
        ids
    } else {
        (0..n).map(|i| i.to_string()).collect()
    };
    let points = Points::new(n, d, data).map_err(|e| npy_err(e.to_string()))?;
    Ok(FeatureTable { ids, points })
}

fn csv_reader(path: &Path) -> Result<csv::Reader<std::io::Cursor<Vec<u8>>>, Error> {
    let bytes = gsl_io::read_capped(path, MAX_FEATURE_FILE_BYTES)
        .map_err(|e| Error::Io { path: path.to_owned(), error: std::io::Error::other(e.to_string()) })?;
    let file = std::io::Cursor::new(bytes);
    Ok(csv::ReaderBuilder::new().has_headers(false).flexible(true).trim(csv::Trim::All).from_reader(file))
}

fn records(path: &Path) -> Result<Vec<(u64, csv::StringRecord)>, Error> {
    let mut out = Vec::new();
    for rec in csv_reader(path)?.records() {
        let rec = rec.map_err(|e| match e.kind() {
            csv::ErrorKind::Io(_) => {
                Error::Io { path: path.to_owned(), error: std::io::Error::other(e.to_string()) }
            }
            _ => Error::Csv { path: path.to_owned(), message: e.to_string() },
        })?;
        if rec.iter().all(str::is_empty) {
            continue; // blank line
        }
        let line = rec.position().map_or(0, |p| p.line());
        out.push((line, rec));
    }
    Ok(out)
}

fn check_unique(path: &Path, ids: &[(u64, String)]) -> Result<(), Error> {
    let mut seen: HashMap<&str, u64> = HashMap::new();
    for (line, id) in ids {
        if id.is_empty() {
            return Err(Error::EmptyId { path: path.to_owned(), line: *line });
        }
        if let Some(first) = seen.insert(id, *line) {
            return Err(Error::DuplicateId { path: path.to_owned(), id: id.clone(), first, second: *line });
        }
    }
    Ok(())
}

fn load_ids(path: &Path) -> Result<Vec<String>, Error> {
    let mut recs = records(path)?;
    if recs.first().is_some_and(|(_, r)| r.get(0) == Some("id")) {
        recs.remove(0);
    }
    let ids: Vec<(u64, String)> =
        recs.into_iter().map(|(line, r)| (line, r.get(0).unwrap_or("").to_string())).collect();
    check_unique(path, &ids)?;
    Ok(ids.into_iter().map(|(_, id)| id).collect())
}

fn load_csv(path: &Path) -> Result<FeatureTable, Error> {
    let mut recs = records(path)?;
    let header = match recs.first() {
        Some((_, r)) if r.iter().any(|f| f.parse::<f64>().is_err()) => Some(recs.remove(0).1),
        _ => None,
    };
    let has_ids = header.as_ref().is_some_and(|h| h.get(0).is_some_and(|f| f.eq_ignore_ascii_case("id")));
    let Some((first_line, first)) = recs.first() else {
        return Err(Error::Empty { path: path.to_owned() });
    };
    let (first_line, width) = (*first_line, first.len());
    if let Some(h) = &header {
        if h.len() != width {
            return Err(Error::Ragged {
                path: path.to_owned(),
                line: first_line,
                got: width,
                expected: h.len(),
                first_line: h.position().map_or(1, |p| p.line()),
            });
        }
    }
    let d = width - usize::from(has_ids);
    if d == 0 {
        return Err(Error::NoColumns { path: path.to_owned() });
    }
    let column_name = |c: usize| match header.as_ref().and_then(|h| h.get(c)) {
        Some(name) => format!("{} ('{name}')", c + 1),
        None => (c + 1).to_string(),
    };
    let mut data = Vec::with_capacity(recs.len() * d);
    let mut ids = Vec::with_capacity(recs.len());
    for (row, (line, rec)) in recs.iter().enumerate() {
        if rec.len() != width {
            return Err(Error::Ragged {
                path: path.to_owned(),
                line: *line,
                got: rec.len(),
                expected: width,
                first_line,
            });
        }
        let mut fields = rec.iter().enumerate();
        if has_ids {
            ids.push((*line, fields.next().map(|(_, f)| f.to_string()).unwrap_or_default()));
        } else {
            ids.push((*line, row.to_string()));
        }
        for (c, field) in fields {
            let v: f64 = field.parse().map_err(|_| Error::NotNumber {
                path: path.to_owned(),
                line: *line,
                column: column_name(c),
                value: field.to_string(),
            })?;
            if !v.is_finite() {
                return Err(Error::NonFinite {
                    path: path.to_owned(),
                    place: format!("line {line}, column {}", column_name(c)),
                    value: field.to_string(),
                });
            }
            data.push(v);
        }
    }
    check_unique(path, &ids)?;
    let n = ids.len();
    let points =
        Points::new(n, d, data).map_err(|e| Error::Csv { path: path.to_owned(), message: e.to_string() })?;
    Ok(FeatureTable { ids: ids.into_iter().map(|(_, id)| id).collect(), points })
}

/// Encodes a row-major [n, d] f64 matrix as `.npy` bytes (little-endian f8, C order).
pub fn npy_bytes(n: usize, d: usize, data: &[f64]) -> std::io::Result<Vec<u8>> {
    assert_eq!(data.len(), n * d, "npy_bytes: data does not match shape");
    let mut buf = std::io::Cursor::new(Vec::new());
    {
        use npyz::WriterBuilder;
        let mut w = npyz::WriteOptions::<f64>::new()
            .default_dtype()
            .writer(&mut buf)
            .shape(&[n as u64, d as u64])
            .begin_nd()?;
        w.extend(data.iter().copied())?;
        w.finish()?;
    }
    Ok(buf.into_inner())
}

/// Encodes ids as the sidecar CSV (`id` header, one id a line).
pub fn ids_csv_bytes(ids: &[String]) -> Vec<u8> {
    #[derive(serde::Serialize)]
    struct IdRow<'a> {
        id: &'a str,
    }
    crate::fsio::csv_bytes(&ids.iter().map(|id| IdRow { id }).collect::<Vec<_>>())
}
