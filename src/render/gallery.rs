//! The gallery.
use super::Renderer;
use crate::Error;
use std::path::{Path, PathBuf};
/// What was written.
#[derive(Debug)]
pub struct Written {
    /// figures
    pub figures: usize,
    /// index
    pub index: PathBuf,
}
/// Writes the gallery.
///
/// # Errors
/// Io.
pub fn write_gallery(_r: &Renderer, dir: &Path, _w: u32, _h: u32) -> Result<Written, Error> {
    Ok(Written {
        figures: 0,
        index: dir.join("index.html"),
    })
}
