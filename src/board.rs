//! Checkerboard geometry: inner-corner counts, square size, corner order (`docs/conventions.md`).

use std::fmt;
use std::str::FromStr;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::Error;

/// Largest board side accepted, in inner corners.
pub const MAX_BOARD_SIDE: u32 = 200;

/// A checkerboard: inner corners `cols x rows` and the square side in metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Board {
    /// Inner corners along a row (board x).
    pub cols: u32,
    /// Inner corners along a column (board y).
    pub rows: u32,
    /// Square side in metres.
    pub square: f64,
}

/// The inner-corner size of a board, as parsed from `COLSxROWS`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct BoardSize {
    /// Inner corners along a row.
    pub cols: u32,
    /// Inner corners along a column.
    pub rows: u32,
}

impl BoardSize {
    /// Number of inner corners.
    pub fn count(&self) -> usize {
        (self.cols * self.rows) as usize
    }
}

impl fmt::Display for BoardSize {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}x{}", self.cols, self.rows)
    }
}

impl FromStr for BoardSize {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        let bad = |reason: &str| Error::InvalidBoard { spec: s.to_string(), reason: reason.to_string() };
        let (c, r) =
            s.split_once(['x', 'X']).ok_or_else(|| bad("expected inner corners as COLSxROWS, for example 9x6"))?;
        let parse =
            |t: &str| t.trim().parse::<u32>().map_err(|_| bad("expected inner corners as COLSxROWS, for example 9x6"));
        let (cols, rows) = (parse(c)?, parse(r)?);
        if cols < 2 || rows < 2 {
            return Err(bad("a board needs at least 2 inner corners in each direction"));
        }
        if cols > MAX_BOARD_SIDE || rows > MAX_BOARD_SIDE {
            return Err(bad(&format!("at most {MAX_BOARD_SIDE} inner corners per side")));
        }
        Ok(BoardSize { cols, rows })
    }
}

impl Board {
    /// A board of the given size and square side.
    pub fn new(size: BoardSize, square: f64) -> Result<Self, Error> {
        if !(square.is_finite() && square > 0.0) {
            return Err(Error::InvalidBoard {
                spec: format!("{size}"),
                reason: format!("square size {square} must be positive"),
            });
        }
        Ok(Board { cols: size.cols, rows: size.rows, square })
    }
    /// Its inner-corner size.
    pub fn size(&self) -> BoardSize {
        BoardSize { cols: self.cols, rows: self.rows }
    }
    /// Corner `k` (row-major) in the board frame, metres.
    pub fn corner(&self, k: usize) -> Vector3<f64> {
        let c = (k % self.cols as usize) as f64;
        let r = (k / self.cols as usize) as f64;
        Vector3::new(c * self.square, r * self.square, 0.0)
    }
    /// All corners in order.
    pub fn corners(&self) -> Vec<Vector3<f64>> {
        (0..self.size().count()).map(|k| self.corner(k)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn parses_board_sizes() {
        assert_eq!("9x6".parse::<BoardSize>().unwrap(), BoardSize { cols: 9, rows: 6 });
        for bad in ["9x0", "abc", "9", "x6", "9x-1", "1x5", "9x6x2", "1000x3"] {
            let e = bad.parse::<BoardSize>().unwrap_err().to_string();
            assert!(e.contains(bad), "{bad}: {e}");
        }
    }
}
