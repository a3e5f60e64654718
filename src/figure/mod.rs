//! Figures as PNG files, drawn with plotters: the font they share, the
//! picture of one session ([`session`]) and the frontier of calm against
//! well-being ([`frontier`]). The comparison's figures live with
//! the comparison (`compare::plot`).
//!
//! Text is drawn in DejaVu Sans, embedded in the binary (the `dejavu`
//! crate), so figures need no system font; `--font` or `MINI_DECISION_FONT`
//! picks another TrueType file.

pub mod frontier;
pub mod session;

use anyhow::{Context, Result, anyhow, bail};
use plotters::prelude::FontStyle;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

pub const FONT_ENV: &str = "MINI_DECISION_FONT";

/// The font the figures use: a file, or the embedded DejaVu Sans.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FontSource {
    Embedded,
    File(PathBuf),
}

static FONT: OnceLock<FontSource> = OnceLock::new();

/// Registers the figures' font (`explicit`, else `$MINI_DECISION_FONT`, else
/// the embedded one); once per process.
pub fn load_font(explicit: Option<&Path>) -> Result<&'static FontSource> {
    if let Some(f) = FONT.get() {
        return Ok(f);
    }
    let chosen = explicit
        .map(Path::to_path_buf)
        .or_else(|| std::env::var_os(FONT_ENV).map(PathBuf::from));
    let (source, bytes): (FontSource, &'static [u8]) = match chosen {
        Some(p) => {
            if !p.is_file() {
                bail!("font {} not found", p.display());
            }
            let bytes = std::fs::read(&p).with_context(|| format!("reading {}", p.display()))?;
            // plotters keeps fonts for the life of the process.
            (FontSource::File(p), Box::leak(bytes.into_boxed_slice()))
        }
        None => (FontSource::Embedded, dejavu::sans::regular()),
    };
    plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).map_err(|_| {
        match &source {
            FontSource::File(p) => anyhow!("{} is not a TrueType/OpenType font", p.display()),
            FontSource::Embedded => anyhow!("the embedded font does not load"),
        }
    })?;
    Ok(FONT.get_or_init(|| source))
}
