//! Real PartNet-Mobility folders load as they are: the hand-written fixture under
//! `tests/fixtures/partnet-style/` has every trait of the real files (no `effort`/`velocity` on
//! `<limit>`, a continuous spout, rpy on origins, several visuals and collisions per link,
//! `semantics.txt`, meshes with MTL files in a subfolder, unit scale, a `mobility_cvx.urdf` with
//! several convex parts in one file, a sliding "switch").

use gsl_env::faucet::expert::Expert;
use gsl_env::faucet::task::AgentKind;
use gsl_env::faucet::urdf::{self, ObjectMeta};
use gsl_env::faucet::{FaucetSuite, Geometry, JointKind, TaskConfig, TurnFaucet};
use gsl_env::Env;
use std::path::{Path, PathBuf};
use std::sync::Arc;

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/partnet-style")
}

#[test]
fn real_style_folders_load_scaled_and_placed_as_maniskill2() {
    let suite = FaucetSuite::from_dir(&fixture()).unwrap();
    assert_eq!(suite.len(), 2);
    let a = &suite.variations[0];
    assert_eq!(a.id, "8001");
    assert_eq!(a.object.switches, vec!["joint_0".to_string(), "joint_1".to_string()]);
    assert_eq!(a.handles.len(), 2);
    // The continuous spout stays a moving joint, not a switch.
    assert_eq!(a.object.joint("joint_2").unwrap().kind, JointKind::Continuous);
    assert_eq!(a.plan.joints.len(), 3);
    let src = a.source.as_ref().unwrap();
    assert_eq!(src.report.urdf, "mobility.urdf");
    assert_eq!(src.report.switches_from, "semantics.txt");
    assert_eq!(src.report.mesh_files, 10);
    assert_eq!(src.scale_from, "0.3 m rule");
    // Unit-sized in the file (1.24 across); 0.3 m after scaling, bottom 1 cm above the ground.
    let (lo, hi) = gsl_env::faucet::bounds(&a.object);
    assert!(((hi - lo).max_element() - 0.3).abs() < 1e-4, "{lo:?} {hi:?}");
    assert!((lo.z - 0.01).abs() < 1e-5, "{lo:?}");
    // PartNet-Mobility is y-up; the fixed root joint's rpy makes the column stand along z.
    assert!(hi.z - lo.z > 0.1 && hi.z - lo.z < 0.2, "{lo:?} {hi:?}");

    let b = &suite.variations[1];
    assert_eq!(b.id, "8002");
    let src = b.source.as_ref().unwrap();
    assert_eq!(src.report.urdf, "mobility_cvx.urdf");
    assert_eq!(src.report.prismatic_switches, vec!["link_2".to_string()]);
    assert_eq!(b.object.switches, vec!["joint_0".to_string()]);
    // One convex piece per part of the convex-decomposed file, not one hull over all three.
    let base = b.object.link("link_1").unwrap();
    assert_eq!(base.collision.len(), 3);
    assert!(base.collision.iter().all(|s| matches!(s.geometry, Geometry::ConvexMesh { .. })));
    assert_eq!(b.plan.bodies[0].shapes.len(), 3);
}

#[test]
fn metadata_overrides_scale_offset_and_semantics() {
    let dir = tempfile::tempdir().unwrap();
    let meta = dir.path().join("info_faucet_train.json");
    std::fs::write(
        &meta,
        r#"{"8001": {"scale": 0.2, "offset": [0.0, 0.0, 0.05],
                     "semantics": [["link_1", "hinge", "switch"], ["link_3", "static", "faucet_base"]],
                     "bbox": {"min": [-1, -1, -1], "max": [1, 1, 1]}}}"#,
    )
    .unwrap();
    let suite = FaucetSuite::from_dir_with(&fixture(), Some(&meta)).unwrap();
    // Only the objects the metadata lists.
    assert_eq!(suite.len(), 1);
    let v = &suite.variations[0];
    assert_eq!(v.object.switches, vec!["joint_1".to_string()]);
    let src = v.source.as_ref().unwrap();
    assert_eq!(
        (src.scale, src.scale_from.as_str(), src.report.switches_from.as_str()),
        (0.2, "metadata", "metadata")
    );
    assert!((src.lift - 0.06).abs() < 1e-6);
    let (lo, hi) = gsl_env::faucet::bounds(&v.object);
    assert!(((hi - lo).max_element() - 0.2 * 1.24).abs() < 1e-4);

    std::fs::write(&meta, r#"{"9999": {}}"#).unwrap();
    let err = FaucetSuite::from_dir_with(&fixture(), Some(&meta)).err().unwrap();
    assert!(matches!(&err, gsl_env::Error::Folder { path, .. } if *path == fixture()), "{err:?}");
    let err = err.to_string();
    assert!(err.contains("9999") && err.contains("no folder"), "{err}");
    std::fs::write(&meta, "[1, 2]").unwrap();
    let err = FaucetSuite::from_dir_with(&fixture(), Some(&meta)).err().unwrap().to_string();
    assert!(err.contains("not a metadata file"), "{err}");
}

#[test]
fn a_continuous_switch_goes_a_quarter_turn_from_zero() {
    // ManiSkill2's rule for a switch without limits: start at 0, target π/2.
    let meta = ObjectMeta {
        semantics: Some(vec![["link_2".into(), "hinge".into(), "switch".into()]]),
        ..Default::default()
    };
    let (obj, _) = urdf::load_with(&fixture().join("8001"), Some(&meta)).unwrap();
    assert_eq!(obj.switches, vec!["joint_2".to_string()]);
    assert_eq!(
        gsl_env::faucet::task::switch_range(f32::NEG_INFINITY, f32::INFINITY, 0.9),
        (0.0, std::f32::consts::FRAC_PI_2)
    );
    let suite = Arc::new(FaucetSuite {
        variations: vec![gsl_env::faucet::Variation::new("x".into(), None, obj).unwrap()],
    });
    let mut env = TurnFaucet::new(suite, TaskConfig::for_agent(AgentKind::Fingertip));
    env.reset(0, 0).unwrap();
    let (angle, target) = env.target_joint().unwrap();
    assert_eq!(angle, 0.0);
    assert!((target - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
}

/// Success rate of the scripted expert over `episodes` seeded episodes of every switch.
fn expert_success(agent: AgentKind, variation: usize, episodes: u64) -> f64 {
    let suite = Arc::new(FaucetSuite::from_dir(&fixture()).unwrap());
    let mut env = TurnFaucet::new(suite, TaskConfig::for_agent(agent));
    let mut wins = 0;
    for seed in 0..episodes {
        env.reset(seed, variation).unwrap();
        let mut expert = Expert::default();
        for _ in 0..env.config.max_steps {
            let a = expert.act(&env);
            let s = env.step(&a).unwrap();
            if s.info.success {
                wins += 1;
                break;
            }
        }
    }
    wins as f64 / episodes as f64
}

#[test]
fn the_expert_turns_real_style_switches_with_the_fingertip() {
    for v in 0..2 {
        let rate = expert_success(AgentKind::Fingertip, v, 6);
        assert!(rate >= 5.0 / 6.0, "variation {v}: {rate}");
    }
}

#[test]
fn the_expert_turns_real_style_switches_with_the_panda() {
    for v in 0..2 {
        let rate = expert_success(AgentKind::Panda, v, 6);
        assert!(rate >= 4.0 / 6.0, "variation {v}: {rate}");
    }
}

/// Copies the fixture's object `id` into `dir` (to break it there).
fn copy_object(id: &str, dir: &Path) -> PathBuf {
    fn copy(from: &Path, to: &Path) {
        std::fs::create_dir_all(to).unwrap();
        for e in std::fs::read_dir(from).unwrap() {
            let e = e.unwrap();
            if e.file_type().unwrap().is_dir() {
                copy(&e.path(), &to.join(e.file_name()));
            } else {
                std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
            }
        }
    }
    let to = dir.join(id);
    copy(&fixture().join(id), &to);
    to
}

#[test]
fn bad_real_style_folders_are_named_errors() {
    let check = |edit: &dyn Fn(&Path), needles: &[&str]| {
        let dir = tempfile::tempdir().unwrap();
        let obj = copy_object("8001", dir.path());
        edit(&obj);
        let err = urdf::load(&obj).unwrap_err().to_string();
        for n in needles {
            assert!(err.contains(n), "{err:?} should mention {n:?}");
        }
    };
    let write = |p: &Path, text: &str| std::fs::write(p, text).unwrap();
    check(
        &|o| write(&o.join("semantics.txt"), "link_3 static faucet_base\n"),
        &["semantics.txt", "no link is labelled 'switch'"],
    );
    check(
        &|o| write(&o.join("semantics.txt"), "link_9 hinge switch\n"),
        &["semantics.txt", "'link_9' is not a link"],
    );
    check(
        &|o| write(&o.join("semantics.txt"), "base hinge switch\n"),
        &["semantics.txt", "'base' has no joint"],
    );
    check(&|o| write(&o.join("semantics.txt"), "link_0 switch\n"), &["semantics.txt", "line 1"]);
    check(
        &|o| std::fs::write(o.join("semantics.txt"), b"link_0 hinge sw\xffitch\n").unwrap(),
        &["semantics.txt", "UTF-8"],
    );
    check(
        &|o| std::fs::remove_file(o.join("textured_objs/original-8.obj")).unwrap(),
        &["link_0", "original-8.obj", "not found"],
    );
    let outside = |o: &Path, to: &str| {
        let u = std::fs::read_to_string(o.join("mobility.urdf")).unwrap();
        write(&o.join("mobility.urdf"), &u.replace("textured_objs/original-8.obj", to));
    };
    check(
        &|o| outside(o, "../8001/textured_objs/original-8.obj"),
        &["original-8.obj", "outside the object's folder"],
    );
    check(&|o| outside(o, "/dev/zero"), &["/dev/zero", "outside the object's folder"]);
    #[cfg(unix)]
    check(
        &|o| {
            let secret = o.parent().unwrap().join("secret.obj");
            write(&secret, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
            std::os::unix::fs::symlink(&secret, o.join("textured_objs/link.obj")).unwrap();
            outside(o, "textured_objs/link.obj");
        },
        &["textured_objs/link.obj", "outside the object's folder"],
    );
    check(&|o| outside(o, "textured_objs"), &["textured_objs", "not a regular file"]);
}
