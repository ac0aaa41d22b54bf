//! Appendix B: training rows from interpolated stimuli and moth positions, the choice of
//! trials, and the cap on rows.
//!
//! Row at frame t (t >= 3): inputs `c0..c3 = c_t, c_{t-1}, c_{t-2}, c_{t-3}` (V, the appendix-A
//! value at the moth), outputs `dx, dy = p_t - p_{t-3}` (m) turned into the **wind frame**:
//! `dx` along the downwind direction, `dy` to its left. In a tunnel whose fan blows along +x
//! this is the tunnel's own frame. A trial of T frames gives T - 3 rows.
use rand::seq::index;

/// Inputs per row: the stimulus now and at the three previous frames.
pub const LAGS: usize = 4;
/// Displacement span in frames (p_t - p_{t-3}).
pub const SPAN: usize = LAGS - 1;
/// Training CSV header (the `gp` module's format).
pub const TRAINING_HEADER: &str = "c0,c1,c2,c3,dx,dy";

/// One training row: `[c0, c1, c2, c3, dx, dy]`.
pub type Row = [f64; 6];

/// A world-frame displacement in the wind frame of a fan blowing toward `downwind_rad`.
pub fn to_wind_frame(dx: f64, dy: f64, downwind_rad: f64) -> (f64, f64) {
    let (s, c) = downwind_rad.sin_cos();
    (c * dx + s * dy, -s * dx + c * dy)
}

/// The rows of one trial: `c` the interpolated value at each frame, `x`, `y` the positions.
pub fn trial_rows(c: &[f64], x: &[f64], y: &[f64], downwind_rad: f64) -> Vec<Row> {
    let n = c.len().min(x.len()).min(y.len());
    (SPAN..n)
        .map(|t| {
            let (dx, dy) = to_wind_frame(x[t] - x[t - SPAN], y[t] - y[t - SPAN], downwind_rad);
            [c[t], c[t - 1], c[t - 2], c[t - 3], dx, dy]
        })
        .collect()
}

/// The paper's choice: half of all trials (at least one), drawn at random among the successful
/// ones; all successful ones when fewer succeeded. Indices in ascending order.
pub fn select_trials(success: &[bool], seed: u64) -> Vec<usize> {
    let ok: Vec<usize> = (0..success.len()).filter(|&i| success[i]).collect();
    let want = (success.len() / 2).max(1).min(ok.len());
    let mut rng = crate::seeds::purpose_stream(seed);
    let mut chosen: Vec<usize> = index::sample(&mut rng, ok.len(), want)
        .into_iter()
        .map(|k| ok[k])
        .collect();
    chosen.sort_unstable();
    chosen
}

/// The row's mirror image about the wind axis: the same inputs, `dy -> -dy`. Mirroring the whole
/// world about the wind axis through the source (arena, plume, sensor array and moth) leaves
/// every sensor's reading at its mirrored place, so the appendix-A value at the mirrored moth is
/// the same number (the interpolation's kernel depends on distances only) and the moth's
/// displacement flips its crosswind part.
pub fn mirror_row(r: &Row) -> Row {
    [r[0], r[1], r[2], r[3], r[4], -r[5]]
}

/// Each row followed by its mirror image ([`mirror_row`]).
pub fn with_mirrors(rows: &[Row]) -> Vec<Row> {
    rows.iter().flat_map(|r| [*r, mirror_row(r)]).collect()
}

/// Training rows from a model's (or a CSV's) flat inputs, four per row (`c0..c3`), and outputs,
/// two per row (`dx`, `dy`).
pub fn rows_of(inputs: &[f64], outputs: &[f64]) -> Vec<Row> {
    inputs
        .chunks_exact(4)
        .zip(outputs.chunks_exact(2))
        .map(|(c, o)| [c[0], c[1], c[2], c[3], o[0], o[1]])
        .collect()
}

/// Whether `rows` are pairs of a row and its mirror image, as [`with_mirrors`] writes them
/// (an empty set is not).
pub fn are_mirror_pairs(rows: &[Row]) -> bool {
    !rows.is_empty()
        && rows.len().is_multiple_of(2)
        && rows.chunks_exact(2).all(|p| p[1] == mirror_row(&p[0]))
}

/// Like [`cap_rows`] for rows that come with their mirror images: a seeded uniform subsample of
/// `max_rows / 2` of the given rows, each followed by its mirror image (all rows and their
/// images when `2 * rows.len() <= max_rows`).
pub fn cap_rows_mirrored(rows: Vec<Row>, max_rows: usize, seed: u64) -> Vec<Row> {
    with_mirrors(&cap_rows(rows, max_rows / 2, seed))
}

/// At most `max_rows` rows, a seeded uniform subsample that keeps the rows' order (all rows
/// when there are no more than that).
pub fn cap_rows(rows: Vec<Row>, max_rows: usize, seed: u64) -> Vec<Row> {
    if rows.len() <= max_rows {
        return rows;
    }
    let mut rng = crate::seeds::purpose_stream(seed);
    let mut keep = index::sample(&mut rng, rows.len(), max_rows).into_vec();
    keep.sort_unstable();
    keep.into_iter().map(|i| rows[i]).collect()
}

/// The training CSV (`c0,c1,c2,c3,dx,dy`, V and m) with every value written exactly (shortest
/// representation that reads back to the same number), so training from the file is the same
/// as training from memory.
pub fn training_csv(rows: &[Row]) -> String {
    let mut csv = crate::util::CsvText::new(TRAINING_HEADER.split(','));
    for r in rows {
        csv.row(r.iter().map(f64::to_string));
    }
    csv.into_string()
}
