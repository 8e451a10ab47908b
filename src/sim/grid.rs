//! Regular 2D grids: the terrain's height field, the DTM and the traversability map
//! are all one `Grid<T>` over one `GridSpec`, so cell lookup, bounds and neighbourhoods
//! are written once.

use nalgebra::Point2;

/// Cells per axis at most: 512 m at the DTM's 0.25 m, ten times the preset worlds.
pub const MAX_CELLS_PER_AXIS: usize = 2048;

/// The placement of a grid: lower-left corner, square cell size, and cell counts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridSpec {
    origin: Point2<f64>,
    resolution: f64,
    cols: usize,
    rows: usize,
}

/// A cell, by column (x) and row (y).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct CellIndex {
    pub col: usize,
    pub row: usize,
}

impl GridSpec {
    /// The grid of `resolution`-sized cells covering `width` x `height` metres from
    /// `origin`. Degenerate sizes are widened to one cell of at least 1 cm, and each
    /// axis is capped at [`MAX_CELLS_PER_AXIS`] cells (the rest of a huge extent is off
    /// the grid), so any input yields a usable grid of bounded memory.
    pub fn covering(origin: Point2<f64>, width: f64, height: f64, resolution: f64) -> Self {
        let resolution = if resolution.is_finite() && resolution >= 0.01 {
            resolution
        } else {
            0.25
        };
        let count = |extent: f64| {
            if extent.is_finite() && extent > 0.0 {
                ((extent / resolution).ceil() as usize).clamp(1, MAX_CELLS_PER_AXIS)
            } else {
                1
            }
        };
        Self {
            origin,
            resolution,
            cols: count(width),
            rows: count(height),
        }
    }

    pub fn origin(&self) -> Point2<f64> {
        self.origin
    }

    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    pub fn cols(&self) -> usize {
        self.cols
    }

    pub fn rows(&self) -> usize {
        self.rows
    }

    pub fn len(&self) -> usize {
        self.cols * self.rows
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The cell containing `p`, if `p` is on the grid.
    pub fn cell_of(&self, p: &Point2<f64>) -> Option<CellIndex> {
        let fx = (p.x - self.origin.x) / self.resolution;
        let fy = (p.y - self.origin.y) / self.resolution;
        if !(fx >= 0.0 && fy >= 0.0) {
            return None;
        }
        let (col, row) = (fx as usize, fy as usize);
        (col < self.cols && row < self.rows).then_some(CellIndex { col, row })
    }

    /// The centre of a cell.
    pub fn center_of(&self, cell: CellIndex) -> Point2<f64> {
        Point2::new(
            self.origin.x + (cell.col as f64 + 0.5) * self.resolution,
            self.origin.y + (cell.row as f64 + 0.5) * self.resolution,
        )
    }

    fn index(&self, cell: CellIndex) -> Option<usize> {
        (cell.col < self.cols && cell.row < self.rows).then_some(cell.row * self.cols + cell.col)
    }

    /// The cell `dc` columns and `dr` rows away, if it is on the grid.
    pub fn offset(&self, cell: CellIndex, dc: isize, dr: isize) -> Option<CellIndex> {
        let col = cell.col.checked_add_signed(dc)?;
        let row = cell.row.checked_add_signed(dr)?;
        (col < self.cols && row < self.rows).then_some(CellIndex { col, row })
    }

    /// The cells whose centres lie within the axis-aligned box `[min, max]`, clipped to
    /// the grid.
    pub fn cells_in_box(
        &self,
        min: Point2<f64>,
        max: Point2<f64>,
    ) -> impl Iterator<Item = CellIndex> + use<> {
        let to_range = |lo: f64, hi: f64, origin: f64, n: usize| {
            let a = ((lo - origin) / self.resolution - 0.5).ceil().max(0.0);
            let b = ((hi - origin) / self.resolution - 0.5).floor();
            if !(a.is_finite() && b.is_finite()) || b < a {
                return 0..0;
            }
            (a as usize).min(n)..((b as usize) + 1).min(n)
        };
        let cols = to_range(min.x, max.x, self.origin.x, self.cols);
        let rows = to_range(min.y, max.y, self.origin.y, self.rows);
        rows.flat_map(move |row| cols.clone().map(move |col| CellIndex { col, row }))
    }
}

/// A value per cell of a `GridSpec`.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid<T> {
    spec: GridSpec,
    cells: Vec<T>,
}

impl<T: Clone> Grid<T> {
    pub fn filled(spec: GridSpec, value: T) -> Self {
        Self {
            spec,
            cells: vec![value; spec.len()],
        }
    }

    pub fn fill(&mut self, value: T) {
        self.cells.fill(value);
    }
}

impl<T> Grid<T> {
    pub fn spec(&self) -> &GridSpec {
        &self.spec
    }

    pub fn get(&self, cell: CellIndex) -> Option<&T> {
        self.spec.index(cell).and_then(|i| self.cells.get(i))
    }

    pub fn get_mut(&mut self, cell: CellIndex) -> Option<&mut T> {
        self.spec.index(cell).and_then(|i| self.cells.get_mut(i))
    }

    /// The value of the cell containing `p`.
    pub fn at(&self, p: &Point2<f64>) -> Option<&T> {
        self.spec.cell_of(p).and_then(|c| self.get(c))
    }

    pub fn at_mut(&mut self, p: &Point2<f64>) -> Option<&mut T> {
        let cell = self.spec.cell_of(p)?;
        self.get_mut(cell)
    }

    /// Every cell with its value, row by row.
    pub fn iter(&self) -> impl Iterator<Item = (CellIndex, &T)> {
        let cols = self.spec.cols.max(1);
        self.cells.iter().enumerate().map(move |(i, v)| {
            (
                CellIndex {
                    col: i % cols,
                    row: i / cols,
                },
                v,
            )
        })
    }
}

impl Grid<f64> {
    /// Bilinear interpolation between cell centres, clamped at the borders: a smooth
    /// field from samples, which the terrain needs for slopes that do not jump at
    /// cell edges.
    pub fn interpolate(&self, p: &Point2<f64>) -> f64 {
        let s = &self.spec;
        let fx = ((p.x - s.origin.x) / s.resolution - 0.5).clamp(0.0, (s.cols - 1) as f64);
        let fy = ((p.y - s.origin.y) / s.resolution - 0.5).clamp(0.0, (s.rows - 1) as f64);
        let (fx, fy) = if fx.is_finite() && fy.is_finite() {
            (fx, fy)
        } else {
            (0.0, 0.0)
        };
        let (c0, r0) = (fx.floor() as usize, fy.floor() as usize);
        let (c1, r1) = ((c0 + 1).min(s.cols - 1), (r0 + 1).min(s.rows - 1));
        let (tx, ty) = (fx - c0 as f64, fy - r0 as f64);
        let v = |col, row| self.get(CellIndex { col, row }).copied().unwrap_or(0.0);
        let bottom = v(c0, r0) * (1.0 - tx) + v(c1, r0) * tx;
        let top = v(c0, r1) * (1.0 - tx) + v(c1, r1) * tx;
        bottom * (1.0 - ty) + top * ty
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_map_points_and_back() {
        let spec = GridSpec::covering(Point2::new(0.0, 0.0), 10.0, 5.0, 0.5);
        assert_eq!((spec.cols(), spec.rows()), (20, 10));
        let cell = spec.cell_of(&Point2::new(2.3, 4.9)).expect("on the grid");
        assert_eq!(cell, CellIndex { col: 4, row: 9 });
        assert_eq!(spec.center_of(cell), Point2::new(2.25, 4.75));
        assert_eq!(spec.cell_of(&Point2::new(-0.1, 1.0)), None);
        assert_eq!(spec.cell_of(&Point2::new(f64::NAN, 1.0)), None);
        assert_eq!(spec.offset(cell, 0, 1), None);
    }

    #[test]
    fn degenerate_and_huge_specs_still_give_a_bounded_grid() {
        let spec = GridSpec::covering(Point2::new(0.0, 0.0), f64::NAN, -3.0, 0.0);
        assert_eq!(spec.len(), 1);
        let huge = GridSpec::covering(Point2::new(0.0, 0.0), 1e12, 1e12, 0.25);
        assert_eq!(huge.len(), MAX_CELLS_PER_AXIS * MAX_CELLS_PER_AXIS);
    }

    #[test]
    fn box_query_returns_cells_with_centres_inside() {
        let spec = GridSpec::covering(Point2::new(0.0, 0.0), 4.0, 4.0, 1.0);
        let cells: Vec<_> = spec
            .cells_in_box(Point2::new(0.6, 0.6), Point2::new(2.5, 1.6))
            .collect();
        assert_eq!(
            cells,
            vec![CellIndex { col: 1, row: 1 }, CellIndex { col: 2, row: 1 },]
        );
    }

    #[test]
    fn interpolation_is_exact_at_centres_and_linear_between() {
        let spec = GridSpec::covering(Point2::new(0.0, 0.0), 2.0, 1.0, 1.0);
        let mut grid = Grid::filled(spec, 0.0);
        if let Some(v) = grid.get_mut(CellIndex { col: 1, row: 0 }) {
            *v = 2.0;
        }
        assert_eq!(grid.interpolate(&Point2::new(0.5, 0.5)), 0.0);
        assert_eq!(grid.interpolate(&Point2::new(1.0, 0.5)), 1.0);
        assert_eq!(grid.interpolate(&Point2::new(9.0, 0.5)), 2.0);
    }
}
