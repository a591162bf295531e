//! What the fuzz targets (`fuzz/`, `cargo fuzz`) feed every loader: arbitrary bytes in, an
//! `Ok` or an error out, never a panic. The same functions replay the committed corpora as
//! ordinary tests on stable (`tests/fuzz_corpus.rs`).

use std::path::Path;

/// A URDF document (and the object built from it, meshes answered as missing).
pub fn urdf(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let _ = gsl_env::urdf_xml::read(text);
    let _ = gsl_env::faucet::urdf::parse("fuzz", text, None, Path::new("fuzz/mobility.urdf"), |_| {
        Err(gsl_env::Error::MeshRead("no meshes in fuzzing".into()))
    });
}

/// An OBJ mesh, whole and by parts.
pub fn obj(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let _ = gsl_env::faucet::TriMesh::from_obj(text);
    let _ = gsl_env::faucet::TriMesh::obj_parts(text);
}

/// A `.npy` array.
pub fn npy(data: &[u8]) {
    let _ = gsl_pointcloud::npy::read(data);
}

/// A PLY mesh or cloud (ply-rs reads files: the bytes go to a temporary one).
pub fn ply(data: &[u8]) {
    let Ok(dir) = tempfile::tempdir() else { return };
    let path = dir.path().join("fuzz.ply");
    if std::fs::write(&path, data).is_ok() {
        let _ = gsl_pointcloud::Mesh::load(&path);
        let _ = gsl_pointcloud::load_points(&path);
    }
}

/// A run config over the quick preset.
pub fn config(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let _ = crate::pipeline::config::RunConfig::parse_over(
        crate::pipeline::config::RunConfig::preset(crate::pipeline::config::Preset::Quick),
        text,
    );
}

/// A fuzz target's body.
pub type Target = fn(&[u8]);

/// The targets by name (the `fuzz/corpus/<name>/` folders).
pub const TARGETS: [(&str, Target); 5] =
    [("urdf", urdf), ("obj", obj), ("npy", npy), ("ply", ply), ("config", config)];
