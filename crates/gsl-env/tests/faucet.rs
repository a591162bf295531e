use gsl_env::faucet::expert::Expert;
use gsl_env::faucet::generator::{generate, suite_families, Family};
use gsl_env::faucet::sim::{EffectorParams, ObjectPlan, Scene};
use gsl_env::faucet::task::AgentKind;
use gsl_env::faucet::urdf;
use gsl_env::faucet::{FaucetSuite, TaskConfig, TurnFaucet};
use gsl_env::Error;
use gsl_env::{Env, EnvError};
use rapier3d::math::{Pose, Vector};
use std::path::Path;
use std::sync::{Arc, OnceLock};

fn suite() -> Arc<FaucetSuite> {
    static SUITE: OnceLock<Arc<FaucetSuite>> = OnceLock::new();
    SUITE.get_or_init(|| Arc::new(FaucetSuite::builtin(60, 0).unwrap())).clone()
}

#[test]
fn generator_is_deterministic_and_seed_dependent() {
    for i in [0, 7, 33] {
        let a = urdf::export_files(&generate(i, 60, 0).1);
        let b = urdf::export_files(&generate(i, 60, 0).1);
        assert_eq!(a, b, "faucet {i}: same seed, different files");
        let c = urdf::export_files(&generate(i, 60, 1).1);
        assert_ne!(a[0], c[0], "faucet {i}: the seed changes nothing");
    }
}

#[test]
fn suite_has_the_real_mix_of_families_and_sizes() {
    let fams = suite_families(60, 0);
    let count = |f| fams.iter().filter(|&&x| x == f).count();
    assert_eq!(
        [Family::Lever, Family::RotatingSpout, Family::TwoKnob, Family::WallMounted, Family::CurvedSpout]
            .map(count),
        [16, 13, 21, 5, 5]
    );
    for v in &suite().variations {
        let info = v.info.as_ref().unwrap();
        assert!((0.145..=0.2651).contains(&info.size), "{}: size {}", info.id, info.size);
        assert_eq!(info.num_handles, if info.family == Family::TwoKnob { 2 } else { 1 });
        assert_eq!(v.handles.len(), info.num_handles);
        // The recorded size is the real extent of the rest-pose mesh.
        let (lo, hi) = gsl_env::faucet::bounds(&v.object);
        assert!(((hi - lo).max_element() - info.size).abs() < 1e-3, "{}", info.id);
    }
}

#[test]
fn export_then_load_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    for i in [1, 5, 7, 19, 32] {
        let (_, obj) = generate(i, 60, 0);
        let folder = urdf::export(&obj, dir.path()).unwrap();
        assert!(folder.join("mobility.urdf").exists() && folder.join("textured_objs/base.obj").exists());
        let loaded = urdf::load(&folder).unwrap();
        assert_eq!(loaded.joints, obj.joints);
        assert_eq!(loaded.switches, obj.switches);
        for (a, b) in loaded.links.iter().zip(&obj.links) {
            assert_eq!(a.name, b.name);
            assert_eq!(a.collision, b.collision);
        }
        let (ma, mb) = (gsl_env::faucet::surface_mesh(&loaded), gsl_env::faucet::surface_mesh(&obj));
        assert_eq!(ma.triangles, mb.triangles);
        for (p, q) in ma.vertices.iter().zip(&mb.vertices) {
            assert!((Vector::from(*p) - Vector::from(*q)).length() < 1e-6);
        }
        // Exporting the loaded object again gives the same files, meshes included.
        assert_eq!(urdf::export_files(&loaded), urdf::export_files(&obj));
    }
    let from_dir = FaucetSuite::from_dir(dir.path()).unwrap();
    assert_eq!(from_dir.len(), 5);
}

fn run_expert(env: &mut TurnFaucet, variation: usize, episodes: u64) -> usize {
    let mut ok = 0;
    for e in 0..episodes {
        env.reset(1000 * e + variation as u64, variation).unwrap();
        let mut expert = Expert::default();
        loop {
            let s = env.step(&expert.act(env)).unwrap();
            // Success is sticky: the episode is decided at its first success.
            if s.info.success || s.terminated || s.truncated {
                ok += usize::from(s.info.success);
                break;
            }
        }
    }
    ok
}

/// The fingertip expert's bar, in the default run (seconds): every faucet, 50 seeded episodes,
/// at least 90%.
#[test]
fn expert_solves_every_faucet_at_least_90_percent() {
    let suite = suite();
    let mut env = TurnFaucet::new(suite.clone(), TaskConfig::for_agent(AgentKind::Fingertip));
    for v in 0..suite.len() {
        let ok = run_expert(&mut env, v, 50);
        assert!(ok >= 45, "{}: expert {ok}/50", suite.variations[v].id);
    }
}

#[test]
fn random_policy_rarely_succeeds_and_rewards_are_bounded() {
    let mut env = TurnFaucet::new(suite(), TaskConfig::for_agent(AgentKind::Fingertip));
    let mut rng = 12345u64;
    let mut successes = 0;
    for v in [0, 10, 20, 30, 40] {
        env.reset(v as u64, v).unwrap();
        loop {
            let a: Vec<f32> = (0..3)
                .map(|_| {
                    rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    (rng >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
                })
                .collect();
            let s = env.step(&a).unwrap();
            assert!(s.reward.is_finite() && s.reward <= 1.0 && s.reward > -1.0, "reward {}", s.reward);
            assert!(s.obs.iter().all(|x| x.is_finite()));
            if s.terminated || s.truncated {
                successes += usize::from(s.info.success);
                break;
            }
        }
    }
    assert!(successes <= 1, "random actions solved {successes}/5");
}

#[test]
fn a_seeded_episode_is_bit_identical() {
    let run = || {
        let mut env = TurnFaucet::new(suite(), TaskConfig::for_agent(AgentKind::Fingertip));
        let mut obs = env.reset(42, 13).unwrap();
        let mut expert = Expert::default();
        let mut trace = Vec::new();
        for _ in 0..60 {
            let s = env.step(&expert.act(&env)).unwrap();
            trace.extend(s.obs.iter().map(|x| x.to_bits()));
            trace.push(s.reward.to_bits());
            obs = s.obs;
        }
        (trace, obs)
    };
    assert_eq!(run(), run());
}

#[test]
fn joint_limits_hold_under_pushing() {
    // The target is the upper limit itself, and episodes do not end at success: the expert
    // keeps pushing ahead of the handle, into the limit, for the whole episode.
    let suite = suite();
    let cfg = TaskConfig { target_fraction: 1.0, ..TaskConfig::for_agent(AgentKind::Fingertip) };
    let mut env = TurnFaucet::new(suite.clone(), cfg);
    for v in [3, 7, 13, 32, 49] {
        env.reset(v as u64, v).unwrap();
        let mut expert = Expert::default();
        let (mut highest, mut lowest) = (f32::MIN, f32::MAX);
        let mut upper = 0.0;
        for _ in 0..200 {
            env.step(&expert.act(&env)).unwrap();
            let p = env.privileged().unwrap();
            // target = lower + 1.0 (upper - lower) = upper
            upper = p.target_angle;
            highest = highest.max(p.angle);
            lowest = lowest.min(p.angle);
        }
        assert!(
            highest > upper - 0.1,
            "{}: the expert never reached the limit ({highest} of {upper})",
            suite.variations[v].id
        );
        assert!(
            highest < upper + 0.03,
            "{}: pushed to {highest} past the upper limit {upper}",
            suite.variations[v].id
        );
        assert!(lowest > -0.03, "{}: went below the lower limit: {lowest}", suite.variations[v].id);
    }
    // And the raw joint: a torque far beyond what the fingertip can give stops near the limit.
    let (_, obj) = generate(7, 60, 0);
    let plan = Arc::new(ObjectPlan::new(&obj).unwrap());
    let mut s = Scene::new(
        plan.clone(),
        Pose::IDENTITY,
        Vector::new(0.0, -0.3, 0.3),
        EffectorParams::default(),
        0.01,
    );
    let axis = s.joint_frame(0).rotation * Vector::X;
    for _ in 0..300 {
        let b = &mut s.world.bodies[s.bodies[plan.joints[0].child_body]];
        b.reset_torques(false);
        b.add_torque(axis * 0.5, true);
        s.step(Vector::new(0.0, -0.3, 0.3));
    }
    assert!((s.joint_state(0).0 - plan.joints[0].upper).abs() < 0.1);
}

#[test]
fn bad_actions_and_variations_are_errors() {
    let mut env = TurnFaucet::new(suite(), TaskConfig::for_agent(AgentKind::Fingertip));
    assert_eq!(env.step(&[0.0; 3]).unwrap_err(), EnvError::NotReset);
    assert_eq!(env.reset(0, 60).unwrap_err(), EnvError::UnknownVariation { variation: 60, count: 60 });
    env.reset(0, 0).unwrap();
    assert_eq!(env.step(&[0.0; 2]).unwrap_err(), EnvError::ActionLength { got: 2, expected: 3 });
    // A non-finite action names the env (its variation) and the step.
    let msg = env.step(&[0.0, f32::NAN, 0.0]).unwrap_err().to_string();
    assert!(msg.contains("faucet-0000") && msg.contains("step 1") && msg.contains("component 1"), "{msg}");
}

fn write_object(dir: &Path, urdf: &str, obj: Option<&str>) -> std::path::PathBuf {
    let d = dir.join("thing");
    std::fs::create_dir_all(d.join("textured_objs")).unwrap();
    std::fs::write(d.join("mobility.urdf"), urdf).unwrap();
    if let Some(o) = obj {
        std::fs::write(d.join("textured_objs/handle.obj"), o).unwrap();
    }
    d
}

fn urdf_with(joint: &str, mesh: &str) -> String {
    format!(
        r#"<robot name="thing">
  <link name="base"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <link name="handle"><visual><geometry><mesh filename="{mesh}"/></geometry></visual></link>
  {joint}
</robot>"#
    )
}

const GOOD_JOINT: &str = r#"<joint name="hinge" type="revolute"><parent link="base"/><child link="handle"/><axis xyz="0 0 1"/><limit lower="0" upper="1.5" effort="1" velocity="1"/></joint>"#;
const TETRA: &str = "v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nv 0 0 0.05\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";

#[test]
fn a_users_urdf_with_mesh_collision_loads_and_simulates() {
    let dir = tempfile::tempdir().unwrap();
    let d = write_object(dir.path(), &urdf_with(GOOD_JOINT, "textured_objs/handle.obj"), Some(TETRA));
    let obj = urdf::load(&d).unwrap();
    assert_eq!(obj.switches, vec!["hinge".to_string()]);
    // No collision given for the handle: it collides as its mesh's convex decomposition.
    assert!(matches!(
        obj.link("handle").unwrap().collision[0].geometry,
        gsl_env::faucet::Geometry::Mesh { .. }
    ));
    let suite = Arc::new(FaucetSuite::from_dir(dir.path()).unwrap());
    let mut env = TurnFaucet::new(suite, TaskConfig::for_agent(AgentKind::Fingertip));
    env.reset(0, 0).unwrap();
    env.step(&[0.0, 0.0, 0.0]).unwrap();
}

#[test]
fn malformed_objects_are_named_errors() {
    let dir = tempfile::tempdir().unwrap();
    let cases: Vec<(String, Option<&str>, &str)> = vec![
        (
            urdf_with(GOOD_JOINT, "textured_objs/missing.obj"),
            Some(TETRA),
            "mesh 'textured_objs/missing.obj' not found",
        ),
        (
            urdf_with(
                &GOOD_JOINT.replace(r#"<limit lower="0" upper="1.5" effort="1" velocity="1"/>"#, ""),
                "textured_objs/handle.obj",
            ),
            Some(TETRA),
            "no revolute joint with a range to turn",
        ),
        (
            // Without semantics.txt naming it, a continuous joint is not a switch.
            urdf_with(&GOOD_JOINT.replace("revolute", "continuous"), "textured_objs/handle.obj"),
            Some(TETRA),
            "no revolute joint with a range to turn",
        ),
        (
            urdf_with(&GOOD_JOINT.replace("0 0 1", "0 0 0"), "textured_objs/handle.obj"),
            Some(TETRA),
            "axis [0.0, 0.0, 0.0]",
        ),
        (
            urdf_with(&GOOD_JOINT.replace("0 0 1", "0 nan 1"), "textured_objs/handle.obj"),
            Some(TETRA),
            "xyz=\"0 nan 1\": 'nan' is not a finite number",
        ),
        (
            urdf_with(GOOD_JOINT, "textured_objs/handle.obj"),
            Some("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n"),
            "line 2: vertex 2 is not finite",
        ),
        (
            urdf_with(GOOD_JOINT, "textured_objs/handle.obj"),
            Some("v 0 0 0\nf 1 2 3\n"),
            "face index 2 out of range",
        ),
        (
            urdf_with(&GOOD_JOINT.replace("upper=\"1.5\"", "upper=\"-1\""), "textured_objs/handle.obj"),
            Some(TETRA),
            "limits [0, -1]",
        ),
        ("<robot name=\"x\"><link".to_string(), None, "not a valid URDF"),
        (urdf_with(GOOD_JOINT, "../outside.obj"), Some(TETRA), "outside the object's folder"),
        (urdf_with(GOOD_JOINT, "/etc/hostname"), Some(TETRA), "outside the object's folder"),
        (
            urdf_with(GOOD_JOINT, "textured_objs/handle.obj").replace("<mesh ", "<mesh scale=\"nan 1 1\" "),
            Some(TETRA),
            "not a finite number",
        ),
        (
            urdf_with(GOOD_JOINT, "textured_objs/handle.obj").replace("<mesh ", "<mesh scale=\"0 1 1\" "),
            Some(TETRA),
            "must be finite and non-zero",
        ),
    ];
    for (text, obj, needle) in cases {
        let _ = std::fs::remove_dir_all(dir.path().join("thing"));
        let d = write_object(dir.path(), &text, obj);
        let err: Error = urdf::load(&d).unwrap_err();
        assert!(err.to_string().contains(needle), "expected {needle:?} in {err}");
        assert!(err.to_string().contains("mobility.urdf"), "error should name the file: {err}");
    }
}

#[test]
fn obj_errors_are_typed_with_the_line() {
    use gsl_env::faucet::TriMesh;
    let err = TriMesh::from_obj("v 0 0 0\nv 1 0 0\n\nf 1 2 9\n").unwrap_err();
    assert!(matches!(err, Error::ObjLine { line: 4, .. }), "{err}");
    assert!(matches!(TriMesh::obj_parts("v 0 0 0\n# no faces\n").unwrap_err(), Error::ObjNoFaces));
    assert_eq!(TriMesh::from_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap().triangles.len(), 1);
}

#[test]
fn an_unknown_suite_version_is_an_error_naming_it() {
    use gsl_env::faucet::SuiteVersion;
    assert_eq!(SuiteVersion::try_from(2).unwrap(), SuiteVersion::V2);
    let e = SuiteVersion::try_from(3).unwrap_err();
    assert_eq!(e.to_string(), "suite version 3 does not exist (valid: 1, 2)");
    // The same check when a saved config says it (serde goes through try_from).
    let e = serde_json::from_str::<SuiteVersion>("0").unwrap_err();
    assert!(e.to_string().contains("suite version 0 does not exist"), "{e}");
}
