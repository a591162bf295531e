//! Episodes as pictures: frames from `gsl_env::render` with a caption (faucet, step, angle,
//! reward, success), written as a PNG still or an animated GIF. Used by `gsl render`, `gsl env
//! render` and the report.

use anyhow::{anyhow, Context, Result};
use gsl_env::faucet::TurnFaucet;
use gsl_env::render::{render, Camera, Frame};
use image::{Delay, RgbImage, RgbaImage};
use plotters::prelude::*;
use std::path::Path;

/// Which camera a picture is taken with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum CameraChoice {
    /// Near the faucet, from the robot's side.
    #[default]
    Closeup,
    /// The faucet with the robot beside it.
    Scene,
    /// ManiSkill2's render camera: the robot and the faucet from afar.
    Overview,
}

impl CameraChoice {
    pub fn camera(self, env: &TurnFaucet) -> Camera {
        match self {
            CameraChoice::Overview => Camera::OVERVIEW,
            CameraChoice::Scene => Camera::scene(gsl_env::render::faucet_center(env)),
            CameraChoice::Closeup => {
                Camera::closeup(gsl_env::render::faucet_center(env), gsl_env::render::faucet_front(env))
            }
        }
    }
}

/// Picture sizes gsl draws (pixels per side).
pub const SIZES: std::ops::RangeInclusive<usize> = 32..=2048;

/// The scene now with `caption` drawn along its top.
pub fn still(env: &TurnFaucet, camera: &Camera, size: usize, caption: &str) -> Result<Frame> {
    if !SIZES.contains(&size) {
        anyhow::bail!("--size {size}: pictures are {} to {} pixels across", SIZES.start(), SIZES.end());
    }
    let mut frame = render(env, camera, size, size);
    draw_caption(&mut frame, caption)?;
    Ok(frame)
}

/// The caption of one step of an episode.
pub fn caption(env: &TurnFaucet, step: usize, reward: Option<f32>, success: bool) -> String {
    let id = env.variation_id().unwrap_or("-");
    let (angle, target) = env.target_joint().unwrap_or((0.0, 0.0));
    let reward = reward.map_or(String::new(), |r| format!("  reward {r:+.3}"));
    let done = if success { "  SUCCESS" } else { "" };
    format!("{id}  step {step}{done}\nangle {angle:.2} / {target:.2} rad{reward}")
}

fn draw_caption(frame: &mut Frame, text: &str) -> Result<()> {
    crate::font::register_font();
    let err = |e| anyhow!("drawing a caption: {e:?}");
    let (w, h) = (frame.width as u32, frame.height as u32);
    let font_px = (frame.height as f64 / 20.0).clamp(9.0, 26.0);
    let root = BitMapBackend::with_buffer(&mut frame.rgb, (w, h)).into_drawing_area();
    let lines: Vec<&str> = text.lines().collect();
    let band = (font_px * (0.3 + 1.2 * lines.len() as f64)) as i32;
    let shade = RGBColor(20, 20, 24).mix(0.55).filled();
    root.draw(&Rectangle::new([(0, 0), (w as i32, band)], shade)).map_err(err)?;
    for (i, line) in lines.iter().enumerate() {
        let at = (4, (font_px * (0.15 + 1.2 * i as f64)) as i32);
        let style = ("sans-serif", font_px).into_font().color(&WHITE);
        root.draw(&Text::new(line.to_string(), at, style)).map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

fn rgb_image(frame: &Frame) -> Result<RgbImage> {
    RgbImage::from_raw(frame.width as u32, frame.height as u32, frame.rgb.clone())
        .ok_or_else(|| anyhow!("internal: a frame of the wrong length"))
}

/// PNG bytes of one frame.
pub fn png_bytes(frame: &Frame) -> Result<Vec<u8>> {
    let mut out = std::io::Cursor::new(Vec::new());
    rgb_image(frame)?.write_to(&mut out, image::ImageOutputFormat::Png).context("encoding a PNG")?;
    Ok(out.into_inner())
}

/// An animated GIF of `frames`, each shown `delay_ms`, looping.
pub fn gif_bytes(frames: &[Frame], delay_ms: u32) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    {
        let mut enc = image::codecs::gif::GifEncoder::new_with_speed(&mut out, 10);
        enc.set_repeat(image::codecs::gif::Repeat::Infinite).context("encoding a GIF")?;
        for f in frames {
            let rgba: RgbaImage = image::DynamicImage::ImageRgb8(rgb_image(f)?).to_rgba8();
            let frame = image::Frame::from_parts(rgba, 0, 0, Delay::from_numer_denom_ms(delay_ms, 1));
            enc.encode_frame(frame).context("encoding a GIF")?;
        }
    }
    Ok(out)
}

/// Writes a picture file atomically: `.gif` for several frames, `.png` for one.
pub fn write(path: &Path, frames: &[Frame], delay_ms: u32) -> Result<()> {
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let bytes = match (ext.as_deref(), frames) {
        (Some("gif"), _) => gif_bytes(frames, delay_ms)?,
        (Some("png"), [one]) => png_bytes(one)?,
        (Some("png"), _) => anyhow::bail!("{}: a PNG holds one picture; write a .gif", path.display()),
        _ => anyhow::bail!("{}: write a .gif (or a .png for one picture)", path.display()),
    };
    crate::fsio::write_atomic(path, &bytes)
}

/// Runs one episode with `act` choosing actions and records every `every`-th step (and the last),
/// stopping at the first success as evaluation does. Returns the frames and whether it succeeded.
pub fn record_episode(
    env: &mut TurnFaucet,
    seed: u64,
    variation: usize,
    camera_choice: CameraChoice,
    size: usize,
    every: usize,
    mut act: impl FnMut(&TurnFaucet, &[f32]) -> Vec<f32>,
) -> Result<(Vec<Frame>, bool)> {
    use gsl_env::Env;
    let mut obs = env.reset(seed, variation)?;
    let camera = camera_choice.camera(env);
    let mut frames = vec![still(env, &camera, size, &caption(env, 0, None, false))?];
    let mut step = 0;
    loop {
        let action = act(env, &obs);
        let s = env.step(&action)?;
        step += 1;
        let done = s.info.success || s.terminated || s.truncated;
        if step % every.max(1) == 0 || done {
            frames.push(still(env, &camera, size, &caption(env, step, Some(s.reward), s.info.success))?);
        }
        obs = s.obs;
        if done {
            return Ok((frames, s.info.success));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gsl_env::faucet::{FaucetSuite, TaskConfig};
    use gsl_env::Env;
    use std::sync::Arc;

    #[test]
    fn the_faucet_is_where_its_projected_bounding_box_says() {
        let suite = Arc::new(FaucetSuite::builtin(2, 0).unwrap());
        let mut env = TurnFaucet::new(suite, TaskConfig::default());
        env.reset(0, 1).unwrap();
        let (w, h) = (160, 120);
        let cam = CameraChoice::Closeup.camera(&env);
        let f = render(&env, &cam, w, h);
        // The projected bounding box of the target handle's mesh, from its eight corners.
        let (lo, hi) = gsl_env::render::faucet_bounds(&env, Some(&[env.target_body().unwrap()]));
        let (mut x0, mut y0, mut x1, mut y1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
        for i in 0..8 {
            let c = [0, 1, 2].map(|a| if i >> a & 1 == 0 { lo[a] } else { hi[a] });
            let (x, y, _) = cam.project(w, h, c).unwrap();
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
        }
        // Every orange pixel (the target's colour, whatever its shading) lies inside that box,
        // and there are some.
        let mut inside = 0;
        for y in 0..h {
            for x in 0..w {
                let [r, g, bl] = f.pixel(x, y).map(i32::from);
                if r > g + 30 && g > bl + 10 {
                    let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
                    assert!(
                        px >= x0 - 1.0 && px <= x1 + 1.0 && py >= y0 - 1.0 && py <= y1 + 1.0,
                        "orange pixel ({x}, {y}) outside the projected box [{x0}, {x1}] x [{y0}, {y1}]"
                    );
                    inside += 1;
                }
            }
        }
        assert!(inside > 10, "{inside} target pixels");
        // The camera's own target is the picture's centre.
        let (cx, cy, _) = cam.project(w, h, cam.target).unwrap();
        assert!((cx - 80.0).abs() < 1e-3 && (cy - 60.0).abs() < 1e-3);
        assert_eq!(f.pixel(0, 0), gsl_env::render::SKY);
    }

    #[test]
    fn gifs_decode_with_the_frames_and_size_asked() {
        let suite = Arc::new(FaucetSuite::builtin(2, 0).unwrap());
        let mut env = TurnFaucet::new(suite, TaskConfig { max_steps: 6, ..TaskConfig::default() });
        let (frames, _) =
            record_episode(&mut env, 0, 0, CameraChoice::Overview, 48, 2, |e, _| vec![0.0; e.action_dim()])
                .unwrap();
        // Reset, steps 2, 4, 6 (the last).
        assert_eq!(frames.len(), 4);
        let bytes = gif_bytes(&frames, 100).unwrap();
        use image::AnimationDecoder;
        let dec = image::codecs::gif::GifDecoder::new(std::io::Cursor::new(bytes)).unwrap();
        let decoded = dec.into_frames().collect_frames().unwrap();
        assert_eq!(decoded.len(), 4);
        assert_eq!(decoded[0].buffer().dimensions(), (48, 48));
    }
}
