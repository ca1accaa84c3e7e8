//! Comparing two display images: 8-bit differences per channel (mean, p99,
//! p99.9, max), PSNR, FLIP (NVIDIA's perceptual metric, the `nv-flip`
//! crate) and the heat map — what `msenv compare`, `demo` and the Python
//! `compare` report.

use msenv_core::metrics::{ImageDiff, heat_colour};

pub struct Comparison {
    pub diff: ImageDiff,
    /// FLIP (LDR), mean over the compared pixels.
    pub flip_mean: f64,
    pub width: usize,
    pub height: usize,
    pub a8: Vec<[u8; 3]>,
    pub b8: Vec<[u8; 3]>,
    pub mask: Option<Vec<bool>>,
}

/// Compares two `w`×`h` images of 8-bit display values, over `mask` where given.
pub fn compare_8bit(w: usize, h: usize, a8: Vec<[u8; 3]>, b8: Vec<[u8; 3]>, mask: Option<Vec<bool>>) -> Comparison {
    let diff = ImageDiff::from_8bit(&a8, &b8, mask.as_deref());
    let flat = |v: &[[u8; 3]]| v.iter().flatten().copied().collect::<Vec<u8>>();
    let fa = nv_flip::FlipImageRgb8::with_data(w as u32, h as u32, &flat(&a8));
    let fb = nv_flip::FlipImageRgb8::with_data(w as u32, h as u32, &flat(&b8));
    let err = nv_flip::flip(fa, fb, nv_flip::DEFAULT_PIXELS_PER_DEGREE).to_vec();
    let (mut sum, mut n) = (0.0f64, 0usize);
    for (i, e) in err.iter().enumerate() {
        if mask.as_ref().is_none_or(|m| m[i]) {
            sum += *e as f64;
            n += 1;
        }
    }
    Comparison { diff, flip_mean: sum / n.max(1) as f64, width: w, height: h, a8, b8, mask }
}

/// The heat map: max over channels of |a − b| (8-bit) through a perceptual
/// colour scale, `scale` at the top; pixels outside the mask dimmed grey.
pub fn heatmap(c: &Comparison, scale: f64) -> Vec<u8> {
    let mut out = Vec::with_capacity(c.width * c.height * 3);
    for i in 0..c.a8.len() {
        if c.mask.as_ref().is_some_and(|m| !m[i]) {
            let g = (c.a8[i].iter().map(|&v| v as u32).sum::<u32>() / 12) as u8;
            out.extend_from_slice(&[g, g, g]);
            continue;
        }
        let d = (0..3).map(|k| c.a8[i][k].abs_diff(c.b8[i][k])).max().unwrap() as f64;
        out.extend_from_slice(&heat_colour(d / scale));
    }
    out
}

/// One cell of [`Bands`]: the pixels in it and their mean 8-bit |a − b| per channel.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Cell {
    pub pixels: usize,
    pub mean: [f64; 3],
}

impl Cell {
    /// The worst channel's mean.
    pub fn worst(&self) -> f64 {
        self.mean.iter().cloned().fold(0.0, f64::max)
    }
}

/// A comparison broken down by the surface's roughness and by N·V (from a
/// G-buffer), so the error of a fast path can be seen where it is: rough
/// lobes, grazing views. Rows are roughness bands `[r_edges[i], r_edges[i+1])`,
/// columns N·V bands; the last band of each includes its upper edge.
#[derive(Clone, Debug, PartialEq)]
pub struct Bands {
    pub r_edges: Vec<f64>,
    pub nv_edges: Vec<f64>,
    /// `cells[i][j]`: roughness band i, N·V band j.
    pub cells: Vec<Vec<Cell>>,
    pub by_roughness: Vec<Cell>,
    pub by_nv: Vec<Cell>,
}

/// The default bands: five of each, 0.2 wide.
pub const BAND_EDGES: [f64; 6] = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0];

/// Breaks `c` down by roughness and N·V, one value of each per pixel;
/// pixels outside `c`'s mask, or with a value outside the edges, are left out.
pub fn bands(c: &Comparison, roughness: &[f32], n_dot_v: &[f32], r_edges: &[f64], nv_edges: &[f64]) -> Bands {
    let band = |edges: &[f64], v: f64| -> Option<usize> {
        let last = edges.len().checked_sub(2)?;
        (0..=last).find(|&i| v >= edges[i] && (v < edges[i + 1] || (i == last && v <= edges[i + 1])))
    };
    let (nr, nn) = (r_edges.len().saturating_sub(1), nv_edges.len().saturating_sub(1));
    let mut sums = vec![vec![(0usize, [0.0f64; 3]); nn]; nr];
    for i in 0..c.a8.len() {
        if c.mask.as_ref().is_some_and(|m| !m[i]) {
            continue;
        }
        let (Some(br), Some(bn)) = (band(r_edges, roughness[i] as f64), band(nv_edges, n_dot_v[i] as f64)) else { continue };
        let cell = &mut sums[br][bn];
        cell.0 += 1;
        for k in 0..3 {
            cell.1[k] += c.a8[i][k].abs_diff(c.b8[i][k]) as f64;
        }
    }
    let cell = |n: usize, s: [f64; 3]| Cell { pixels: n, mean: s.map(|v| if n > 0 { v / n as f64 } else { 0.0 }) };
    let fold = |it: &mut dyn Iterator<Item = (usize, [f64; 3])>| {
        let (n, s) = it.fold((0, [0.0; 3]), |(n, s), (m, t)| (n + m, [s[0] + t[0], s[1] + t[1], s[2] + t[2]]));
        cell(n, s)
    };
    Bands {
        r_edges: r_edges.to_vec(),
        nv_edges: nv_edges.to_vec(),
        cells: sums.iter().map(|row| row.iter().map(|&(n, s)| cell(n, s)).collect()).collect(),
        by_roughness: sums.iter().map(|row| fold(&mut row.iter().copied())).collect(),
        by_nv: (0..nn).map(|j| fold(&mut sums.iter().map(|row| row[j]))).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each pixel lands in its band (the top edge in the last), its
    /// difference averaged there; masked pixels and values outside are left out.
    #[test]
    fn bands_sort_pixels_by_roughness_and_n_dot_v() {
        let a8 = vec![[10, 10, 10], [0, 0, 0], [4, 0, 0], [9, 9, 9]];
        let b8 = vec![[12, 10, 10], [0, 3, 0], [0, 0, 0], [0, 0, 0]];
        let c = Comparison { diff: ImageDiff::from_8bit(&a8, &b8, None), flip_mean: 0.0, width: 4, height: 1, a8, b8, mask: Some(vec![true, true, true, false]) };
        let b = bands(&c, &[0.1, 1.0, 0.15, 0.1], &[0.5, 0.2, 1.5, 0.5], &[0.0, 0.5, 1.0], &[0.0, 0.5, 1.0]);
        assert_eq!(b.cells[0][1], Cell { pixels: 1, mean: [2.0, 0.0, 0.0] });
        assert_eq!(b.cells[1][0], Cell { pixels: 1, mean: [0.0, 3.0, 0.0] });
        assert_eq!(b.by_roughness[0].pixels, 1, "N·V 1.5 is outside, the fourth pixel masked");
        assert_eq!(b.by_nv[0], Cell { pixels: 1, mean: [0.0, 3.0, 0.0] });
        assert_eq!(b.by_nv[1].worst(), 2.0);
    }
}
