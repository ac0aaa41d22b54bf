//! A grid of cell centres over an arena's field (the cells of the plume's maps).
use super::Field;

/// Cell centres over the field, row-major from the bottom row.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldGrid {
    /// Number of columns (cells along x), at least 1.
    pub nx: usize,
    /// Number of rows (cells along y), at least 1.
    pub ny: usize,
    /// The `nx * ny` cell centres (x, y) in the arena's world frame, m: column `i` of row `j`
    /// is `points[j * nx + i]`.
    pub points: Vec<(f64, f64)>,
}

impl FieldGrid {
    /// About `cells_long_side` square cells along the field's longer side.
    pub fn new(field: &Field, cells_long_side: usize) -> FieldGrid {
        let longer = field.width_m().max(field.height_m());
        let cell_m = longer / cells_long_side.max(1) as f64;
        let nx = ((field.width_m() / cell_m).round() as usize).max(1);
        let ny = ((field.height_m() / cell_m).round() as usize).max(1);
        let (cx, cy) = (field.width_m() / nx as f64, field.height_m() / ny as f64);
        let mut points = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                points.push((
                    field.x_min_m + (i as f64 + 0.5) * cx,
                    field.y_min_m + (j as f64 + 0.5) * cy,
                ));
            }
        }
        FieldGrid { nx, ny, points }
    }
}
