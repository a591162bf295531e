//! The faucet suite: the variations an environment draws from, generated or loaded from
//! object folders, and where each one's handle is pushed.

use super::generator::{self, FaucetInfo, SuiteVersion};
use super::sim::ObjectPlan;
use super::spec::ArticulatedObject;
use crate::Error;
use rapier3d::math::Vector;
use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::Arc;

/// Where to push a handle: a point on it, far from the axis, in the child body's frame.
#[derive(Debug, Clone, Copy)]
pub struct HandleGeometry {
    pub joint: usize,
    pub grasp_in_child: Vector,
    /// Distance of the grasp point from the axis.
    pub lever_arm: f32,
}

/// One variation: an object, its simulation plan and its handles.
#[derive(Clone)]
pub struct Variation {
    pub id: String,
    /// Generator record; `None` for objects loaded from a user's folder.
    pub info: Option<FaucetInfo>,
    pub object: Arc<ArticulatedObject>,
    pub plan: Arc<ObjectPlan>,
    pub handles: Vec<HandleGeometry>,
    /// Where a loaded object came from and how it was sized; `None` for the built-in suite.
    pub source: Option<ObjectSource>,
}

/// How an object loaded from a folder was sized and placed, and what the loader found.
#[derive(Debug, Clone, Serialize)]
pub struct ObjectSource {
    pub folder: std::path::PathBuf,
    pub report: super::urdf::LoadReport,
    /// Factor applied to the file's coordinates.
    pub scale: f32,
    /// "metadata", "0.3 m rule" (ManiSkill2's: the largest side of the bounding box becomes
    /// 0.3 m) or "gsl export" (already in metres and placed).
    pub scale_from: String,
    /// How far the object was raised (m): its bottom 1 cm above the ground, or the metadata's
    /// offset plus 1 cm, as ManiSkill2.
    pub lift: f32,
}

/// ManiSkill2's size for a loaded faucet: the largest side of its bounding box (m).
pub const LOADED_SIZE: f32 = 0.3;
/// ManiSkill2's clearance under a loaded faucet (m).
pub const GROUND_CLEARANCE: f32 = 0.01;

impl Variation {
    pub fn new(id: String, info: Option<FaucetInfo>, object: ArticulatedObject) -> Result<Variation, Error> {
        let plan = ObjectPlan::new(&object)
            .map_err(|error| Error::Object { id: id.clone(), error: Box::new(error) })?;
        if plan.switches.is_empty() {
            return Err(Error::NoSwitch { id });
        }
        let handles = plan.switches.iter().map(|&j| handle_geometry(&plan, j)).collect();
        Ok(Variation { id, info, object: Arc::new(object), plan: Arc::new(plan), handles, source: None })
    }
}

fn handle_geometry(plan: &ObjectPlan, joint: usize) -> HandleGeometry {
    let jp = &plan.joints[joint];
    let mesh = &plan.bodies[jp.child_body].mesh;
    let axis = jp.frame_in_child.rotation * Vector::X;
    let anchor = jp.frame_in_child.translation;
    let (mut best, mut best_r, mut axial_sum) = (Vector::ZERO, -1.0f32, 0.0f32);
    for &v in &mesh.vertices {
        let rel = Vector::from(v) - anchor;
        let axial = rel.dot(axis);
        axial_sum += axial;
        let radial = rel - axis * axial;
        if radial.length() > best_r {
            best_r = radial.length();
            best = radial;
        }
    }
    let axial_mid = if mesh.vertices.is_empty() { 0.0 } else { axial_sum / mesh.vertices.len() as f32 };
    HandleGeometry {
        joint,
        grasp_in_child: anchor + axis * axial_mid + best * 0.85,
        lever_arm: best_r * 0.85,
    }
}

/// The set of variations an environment can be reset to.
#[derive(Clone)]
pub struct FaucetSuite {
    pub variations: Vec<Variation>,
}

impl FaucetSuite {
    /// The version-1 procedural suite (`count` faucets from `seed`; the default is 60 from
    /// seed 0).
    pub fn builtin(count: usize, seed: u64) -> Result<FaucetSuite, Error> {
        FaucetSuite::procedural(SuiteVersion::V1, count, seed)
    }

    /// The procedural suite of this version (`docs/suite-v2.md`).
    pub fn procedural(version: SuiteVersion, count: usize, seed: u64) -> Result<FaucetSuite, Error> {
        if count == 0 || count > generator::MAX_SUITE_SIZE {
            return Err(Error::SuiteSize { count, max: generator::MAX_SUITE_SIZE });
        }
        if version == SuiteVersion::V2 && (seed != generator::V2_SEED || count > generator::V2_COUNT) {
            return Err(Error::NotCurated {
                seed,
                count,
                curated_seed: generator::V2_SEED,
                curated_count: generator::V2_COUNT,
            });
        }
        let variations = (0..count)
            .map(|i| {
                let (info, generated) = match version {
                    SuiteVersion::V1 => generator::generate(i, count, seed),
                    SuiteVersion::V2 => generator::generate_v2(i),
                };
                // Run on exactly what `gsl env export` writes, through the same loader.
                let obj = super::urdf::through_files(&generated)?;
                Variation::new(info.id.clone(), Some(info), obj)
            })
            .collect::<Result<_, _>>()?;
        Ok(FaucetSuite { variations })
    }
    /// Every object folder under `dir` (sorted by name), each in the URDF layout.
    pub fn from_dir(dir: &std::path::Path) -> Result<FaucetSuite, Error> {
        FaucetSuite::from_dir_with(dir, None)
    }

    /// The objects under `dir`; with `meta_file` (ManiSkill2's `info_*_train.json` format),
    /// exactly the objects it lists, with its scales, offsets and semantics. Objects are sized
    /// and placed as ManiSkill2 does (see [`ObjectSource`]).
    pub fn from_dir_with(
        dir: &std::path::Path,
        meta_file: Option<&std::path::Path>,
    ) -> Result<FaucetSuite, Error> {
        use super::urdf::{self, ObjectMeta};
        let folder =
            |path: &std::path::Path, message: String| Error::Folder { path: path.to_owned(), message };
        let meta: Option<BTreeMap<String, ObjectMeta>> = match meta_file {
            None => None,
            Some(f) => {
                // ManiSkill2's info_faucet_train.json is 32 KB.
                let text = gsl_io::read_text_capped(f, 64 << 20).map_err(|e| folder(f, e.to_string()))?;
                Some(serde_json::from_str(&text).map_err(|e| {
                    folder(f, format!("not a metadata file ({{\"<object id>\": {{\"scale\": .., \"offset\": [..], \"semantics\": [..]}}}}): {e}"))
                })?)
            }
        };
        let folders: Vec<std::path::PathBuf> = match &meta {
            Some(m) => {
                // An object id names a folder directly under `dir`: never a path that leaves it.
                let one_name = |id: &str| {
                    let mut parts = std::path::Path::new(id).components();
                    matches!((parts.next(), parts.next()), (Some(std::path::Component::Normal(_)), None))
                        && !id.contains('/')
                        && !id.contains('\\')
                };
                if let Some(bad) = m.keys().find(|id| !one_name(id)) {
                    return Err(folder(
                        meta_file.expect("meta"),
                        format!("object id {bad:?} is not a folder name under {} (no '/', '..' or absolute paths)", dir.display()),
                    ));
                }
                let missing: Vec<&str> = m
                    .keys()
                    .filter(|id| urdf::urdf_path(&dir.join(id)).is_none())
                    .map(String::as_str)
                    .collect();
                if !missing.is_empty() {
                    return Err(folder(
                        dir,
                        format!(
                            "{} of the {} objects in {} have no folder with a {} or {} here: {}",
                            missing.len(),
                            m.len(),
                            meta_file.expect("meta").display(),
                            urdf::CVX_URDF_FILE,
                            urdf::URDF_FILE,
                            missing.join(", ")
                        ),
                    ));
                }
                m.keys().map(|id| dir.join(id)).collect()
            }
            None => {
                let entries = std::fs::read_dir(dir).map_err(|e| folder(dir, format!("cannot read: {e}")))?;
                let mut f: Vec<std::path::PathBuf> = entries
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| urdf::urdf_path(p).is_some())
                    .collect();
                f.sort();
                f
            }
        };
        if folders.is_empty() {
            return Err(folder(
                dir,
                format!("no object folders (each needs a {} or {})", urdf::CVX_URDF_FILE, urdf::URDF_FILE),
            ));
        }
        let variations = folders
            .iter()
            .map(|f| {
                let id = f.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                let m = meta.as_ref().and_then(|m| m.get(&id));
                let (mut obj, report) = urdf::load_with(f, m)?;
                // `gsl env export` writes about 2 KB; anything unreadable is no info.
                let info: Option<FaucetInfo> =
                    gsl_io::read_text_capped(&f.join(super::urdf::INFO_FILE), 1 << 20)
                        .ok()
                        .and_then(|t| serde_json::from_str(&t).ok());
                let (scale, scale_from) = match (m.and_then(|m| m.scale), &info) {
                    (Some(s), _) => (s, "metadata"),
                    (None, Some(_)) => (1.0, "gsl export"),
                    (None, None) => {
                        let extent = super::generator::rest_extent(&obj);
                        if !(extent.is_finite() && extent > 0.0) {
                            return Err(folder(f, format!("the object has no extent to scale ({extent} m)")));
                        }
                        (LOADED_SIZE / extent, "0.3 m rule")
                    }
                };
                if !(scale.is_finite() && scale > 0.0) {
                    return Err(folder(f, format!("scale {scale} must be a positive number")));
                }
                let mut lift = 0.0;
                if scale_from != "gsl export" {
                    obj.scale_geometry(scale);
                    lift = match m.and_then(|m| m.offset) {
                        Some(o) => o[2] + GROUND_CLEARANCE,
                        None => -super::bounds(&obj).0.z + GROUND_CLEARANCE,
                    };
                    obj.translate([0.0, 0.0, lift]);
                }
                let mut v = Variation::new(id, info, obj)?;
                v.source = Some(ObjectSource {
                    folder: f.clone(),
                    report,
                    scale,
                    scale_from: scale_from.into(),
                    lift,
                });
                Ok(v)
            })
            .collect::<Result<_, Error>>()?;
        Ok(FaucetSuite { variations })
    }

    pub fn len(&self) -> usize {
        self.variations.len()
    }
    pub fn is_empty(&self) -> bool {
        self.variations.is_empty()
    }
    pub fn index_of(&self, id: &str) -> Option<usize> {
        self.variations.iter().position(|v| v.id == id)
    }
}
