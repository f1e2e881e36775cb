//! Figures of the ridge analysis (to be drawn with the shared plotting module).

use super::report::{SeriesRow, Sheet, StateRidges};
use crate::analysis::state::Frame;
use std::path::Path;

pub fn state_figures(
    _dir: &Path,
    _sheet: &Sheet,
    _frame: &Frame,
    _r: &StateRidges,
) -> Result<(), String> {
    Ok(())
}

pub fn series_figures(_dir: &Path, _rows: &[SeriesRow]) -> Result<(), String> {
    Ok(())
}
