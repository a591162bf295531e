//! The fuzz targets' corpora (`fuzz/corpus/<target>/`: seeds and every crash a fuzzing run has
//! found) replayed on stable: each file goes through its target, which must return, not panic.

#[test]
fn every_fuzz_corpus_file_is_handled_without_a_panic() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/corpus");
    let mut replayed = 0;
    for (name, target) in gsl::fuzz_targets::TARGETS {
        let dir = root.join(name);
        let mut files: Vec<_> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        assert!(!files.is_empty(), "{}: no corpus", dir.display());
        for f in files {
            target(&std::fs::read(&f).unwrap());
            replayed += 1;
        }
    }
    assert!(replayed >= 10);
}
