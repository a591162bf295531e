//! `gsl render` and `gsl env render`: pictures a person can look at, and bad input refused.

mod common;
use common::{err, gsl, ok, p};
use image::AnimationDecoder;

fn gif_frames(path: &std::path::Path) -> Vec<image::Frame> {
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    image::codecs::gif::GifDecoder::new(file).unwrap().into_frames().collect_frames().unwrap()
}

#[test]
fn a_still_of_a_faucet_and_a_gif_of_the_expert() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("f.png");
    ok(gsl().args(["env", "render", "faucet-0003", "--out", p(&png), "--size", "96"]).output().unwrap());
    let img = image::open(&png).unwrap();
    assert_eq!((img.width(), img.height()), (96, 96));
    // Not an empty sky: the faucet and the ground are drawn.
    let rgb = img.to_rgb8();
    let distinct: std::collections::BTreeSet<[u8; 3]> = rgb.pixels().map(|p| p.0).collect();
    assert!(distinct.len() > 20, "{} colours", distinct.len());

    let gif = dir.path().join("e.gif");
    let out = ok(gsl()
        .args(["render", "--policy", "expert", "--variation", "faucet-0003", "--out", p(&gif)])
        .args(["--size", "64", "--every", "5"])
        .output()
        .unwrap());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("episode 0:") && text.contains("success"), "{text}");
    let frames = gif_frames(&gif);
    // The first frame, every fifth step, and the last: at least a start and an end.
    assert!(frames.len() >= 3, "{} frames", frames.len());
    assert_eq!(frames[0].buffer().dimensions(), (64, 64));
    // Two episodes into a folder: one GIF each.
    let out_dir = dir.path().join("eps");
    ok(gsl()
        .args(["render", "--policy", "random", "--variation", "faucet-0001", "--out", p(&out_dir)])
        .args(["--size", "32", "--every", "50", "--episodes", "2"])
        .output()
        .unwrap());
    assert!(out_dir.join("episode-0.gif").exists() && out_dir.join("episode-1.gif").exists());
    // --force replaces those GIFs, never a link put in one's place.
    let victim = dir.path().join("victim.gif");
    std::fs::write(&victim, b"keep").unwrap();
    std::fs::remove_file(out_dir.join("episode-1.gif")).unwrap();
    std::os::unix::fs::symlink(&victim, out_dir.join("episode-1.gif")).unwrap();
    err(
        gsl()
            .args([
                "render",
                "--policy",
                "random",
                "--variation",
                "faucet-0001",
                "--out",
                p(&out_dir),
                "--force",
            ])
            .args(["--size", "32", "--every", "50", "--episodes", "2"])
            .output()
            .unwrap(),
        &["episode-1.gif", "not a regular file"],
    );
    assert!(std::fs::symlink_metadata(out_dir.join("episode-1.gif")).unwrap().file_type().is_symlink());
    assert_eq!(std::fs::read(&victim).unwrap(), b"keep");
}

#[test]
fn bad_input_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let gif = dir.path().join("e.gif");
    let args = |extra: &[&str]| {
        let mut c = gsl();
        c.args(["render", "--variation", "faucet-0003", "--out", p(&gif)]).args(extra);
        c.output().unwrap()
    };
    err(args(&[]), &["--checkpoint", "--policy"]);
    err(args(&["--policy", "expert", "--size", "5"]), &["--size 5"]);
    err(
        gsl()
            .args(["render", "--policy", "expert", "--variation", "nope", "--out", p(&gif)])
            .output()
            .unwrap(),
        &["unknown variation 'nope'"],
    );
    std::fs::write(&gif, b"x").unwrap();
    err(args(&["--policy", "expert"]), &["exists", "--force"]);
    err(
        gsl().args(["env", "render", "faucet-0003", "--out", p(&dir.path().join("f.jpg"))]).output().unwrap(),
        &["f.jpg", ".png"],
    );
    // A Pendulum checkpoint is not a faucet policy.
    let pend = dir.path().join("pend");
    ok(gsl()
        .args(["train", "--env", "pendulum", "--steps", "4000", "--out", p(&pend), "--quiet"])
        .output()
        .unwrap());
    err(
        gsl()
            .args([
                "render",
                "--checkpoint",
                p(&pend),
                "--variation",
                "faucet-0003",
                "--out",
                p(&dir.path().join("x.gif")),
            ])
            .output()
            .unwrap(),
        &["Pendulum policy"],
    );
}
