//! Garment prints: a PNG (`garment.texture`) or the built-in hula print, sampled at each
//! particle's texture coordinates into the mesh marker's vertex colours.
//!
//! `u` runs across the fabric (around a tube: the print wraps, so it is sampled periodically in
//! `u`), `v` down from the waist (clamped). Sampling is bilinear on the image's texel centres,
//! in sRGB values as stored (RViz blends vertex colours the same way). The hula print is drawn
//! here, by code: a red pāʻū ground with staggered white hibiscus flowers, green leaves between
//! them and a white and gold band above the hem. No downloaded art.

use std::path::Path;

/// Largest accepted image side, px (a print needs far fewer texels than this).
pub const MAX_SIDE: u32 = 8192;

/// Errors of loading a texture: which file and what was wrong.
#[derive(Debug, thiserror::Error)]
pub enum TextureError {
    /// The file cannot be read.
    #[error("garment.texture = {path:?}: cannot read it: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not a PNG the decoder accepts, or is damaged.
    #[error("garment.texture = {path:?}: not a valid PNG: {reason}")]
    Decode {
        /// The file.
        path: String,
        /// The decoder's reason.
        reason: String,
    },
    /// The image has a size we do not take.
    #[error("garment.texture = {path:?}: {width}x{height} px; each side must be 1..={MAX_SIDE}")]
    Size {
        /// The file.
        path: String,
        /// Width, px.
        width: u32,
        /// Height, px.
        height: u32,
    },
}

/// An RGBA image, row 0 at `v = 0`, channels in [0, 1].
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    width: usize,
    height: usize,
    texels: Vec<[f32; 4]>,
}

impl Texture {
    /// An image from texels (row-major, `width × height`); `None` if the sizes disagree.
    pub fn from_texels(width: usize, height: usize, texels: Vec<[f32; 4]>) -> Option<Self> {
        (width > 0 && height > 0 && texels.len() == width * height).then_some(Texture {
            width,
            height,
            texels,
        })
    }

    /// Width, px.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height, px.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The texel at column `x`, row `y`.
    pub fn texel(&self, x: usize, y: usize) -> [f32; 4] {
        self.texels[y * self.width + x]
    }

    /// Reads and decodes a PNG file (any bit depth and colour type; palettes expanded).
    pub fn load(path: &Path) -> Result<Self, TextureError> {
        let name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| TextureError::Read {
            path: name.clone(),
            source,
        })?;
        Self::from_png(&bytes, &name)
    }

    /// Decodes PNG bytes; `name` names the source in errors.
    pub fn from_png(bytes: &[u8], name: &str) -> Result<Self, TextureError> {
        let decode = |e: png::DecodingError| TextureError::Decode {
            path: name.to_string(),
            reason: e.to_string(),
        };
        let mut decoder = png::Decoder::new(bytes);
        decoder.set_transformations(png::Transformations::normalize_to_color8());
        let mut reader = decoder.read_info().map_err(decode)?;
        let (w, h) = (reader.info().width, reader.info().height);
        if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE {
            return Err(TextureError::Size {
                path: name.to_string(),
                width: w,
                height: h,
            });
        }
        let mut buf = vec![0u8; reader.output_buffer_size()];
        let frame = reader.next_frame(&mut buf).map_err(decode)?;
        let channels = frame.color_type.samples();
        let line = frame.line_size;
        let (w, h) = (frame.width as usize, frame.height as usize);
        let mut texels = Vec::with_capacity(w * h);
        for y in 0..h {
            let row = &buf[y * line..y * line + w * channels];
            for px in row.chunks_exact(channels) {
                let c = |k: usize| px[k] as f32 / 255.0;
                texels.push(match channels {
                    1 => [c(0), c(0), c(0), 1.0],
                    2 => [c(0), c(0), c(0), c(1)],
                    3 => [c(0), c(1), c(2), 1.0],
                    _ => [c(0), c(1), c(2), c(3)],
                });
            }
        }
        Ok(Texture {
            width: w,
            height: h,
            texels,
        })
    }

    /// Bilinear sample at `(u, v)`: periodic in `u`, clamped in `v`.
    pub fn sample(&self, u: f32, v: f32) -> [f32; 4] {
        let (w, h) = (self.width as f32, self.height as f32);
        let x = u.rem_euclid(1.0) * w - 0.5;
        let y = v.clamp(0.0, 1.0) * h - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let col = |i: f32| (i as i64).rem_euclid(self.width as i64) as usize;
        let row = |j: f32| (j.max(0.0) as usize).min(self.height - 1);
        let (c0, c1, r0, r1) = (col(x0), col(x0 + 1.0), row(y0), row(y0 + 1.0));
        let mut out = [0.0; 4];
        for (k, o) in out.iter_mut().enumerate() {
            let top = self.texel(c0, r0)[k] * (1.0 - fx) + self.texel(c1, r0)[k] * fx;
            let bottom = self.texel(c0, r1)[k] * (1.0 - fx) + self.texel(c1, r1)[k] * fx;
            *o = top * (1.0 - fy) + bottom * fy;
        }
        out
    }

    /// The built-in hula print, `width × height` texels (u around, v down).
    pub fn hula_print(width: usize, height: usize) -> Self {
        let mut texels = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                let u = (x as f32 + 0.5) / width as f32;
                let v = (y as f32 + 0.5) / height as f32;
                texels.push(hula_texel(u, v));
            }
        }
        Texture {
            width,
            height,
            texels,
        }
    }
}

/// Colours of the hula print.
pub mod print {
    /// The pāʻū's red ground.
    pub const GROUND: [f32; 4] = [0.72, 0.08, 0.13, 1.0];
    /// Hibiscus petals.
    pub const PETAL: [f32; 4] = [0.98, 0.95, 0.93, 1.0];
    /// A flower's heart.
    pub const HEART: [f32; 4] = [0.98, 0.80, 0.15, 1.0];
    /// Leaves between the flowers.
    pub const LEAF: [f32; 4] = [0.12, 0.45, 0.20, 1.0];
    /// The gold stripe of the hem band.
    pub const GOLD: [f32; 4] = [0.93, 0.70, 0.15, 1.0];
    /// Flowers around the skirt (u).
    pub const FLOWERS_AROUND: f32 = 8.0;
    /// Flower rows down the skirt above the hem band (v).
    pub const FLOWER_ROWS: f32 = 3.0;
    /// Where the hem band starts and its stripes (v).
    pub const HEM_BAND: [f32; 4] = [0.84, 0.87, 0.91, 0.94];
}

/// The print at `(u, v)`; periodic in `u`.
pub fn hula_texel(u: f32, v: f32) -> [f32; 4] {
    use print::*;
    let [band0, white1, gold0, white2] = HEM_BAND;
    if v >= band0 {
        // The hem band: white, gold, white stripes on the ground.
        return if (band0..white1).contains(&v) || (gold0..white2).contains(&v) {
            PETAL
        } else if (white1..gold0).contains(&v) {
            GOLD
        } else {
            GROUND
        };
    }
    // Flower cells: FLOWERS_AROUND × FLOWER_ROWS over [0, band0), every other row shifted by
    // half a cell (a staggered print).
    let cv = v / band0 * FLOWER_ROWS;
    let row = cv.floor();
    let shift = if row as i32 % 2 == 1 { 0.5 } else { 0.0 };
    let cu = (u * FLOWERS_AROUND + shift).rem_euclid(FLOWERS_AROUND);
    // Cell-local coordinates in [-1, 1], scaled so a flower is round on a 2.4 m × 0.55 m pāʻū.
    let (lx, ly) = (2.0 * cu.fract() - 1.0, 2.0 * cv.fract() - 1.0);
    let r = (lx * lx + ly * ly).sqrt();
    let th = ly.atan2(lx);
    // Five petals: a rose curve.
    let petal = 0.55 + 0.25 * (2.5 * th).cos().abs();
    if r < 0.14 {
        HEART
    } else if r < petal {
        PETAL
    } else {
        // Two leaves at the cell's corners (ellipses along the diagonal).
        let (dx, dy) = (lx.abs() - 0.82, ly.abs() - 0.82);
        let (a, b) = ((dx + dy) / 1.41, (dx - dy) / 1.41);
        if (a / 0.32).powi(2) + (b / 0.12).powi(2) < 1.0 {
            LEAF
        } else {
            GROUND
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png_bytes(
        w: u32,
        h: u32,
        color: png::ColorType,
        depth: png::BitDepth,
        data: &[u8],
    ) -> Vec<u8> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, w, h);
            enc.set_color(color);
            enc.set_depth(depth);
            let mut wr = enc.write_header().unwrap();
            wr.write_image_data(data).unwrap();
        }
        out
    }

    #[test]
    fn a_png_decodes_to_its_texels_and_samples_at_known_uvs() {
        // 2 × 2: red, green / blue, white.
        let data = [255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255];
        let bytes = png_bytes(2, 2, png::ColorType::Rgb, png::BitDepth::Eight, &data);
        let t = Texture::from_png(&bytes, "test").unwrap();
        assert_eq!((t.width(), t.height()), (2, 2));
        assert_eq!(t.texel(0, 0), [1.0, 0.0, 0.0, 1.0]);
        assert_eq!(t.texel(1, 1), [1.0, 1.0, 1.0, 1.0]);
        // Texel centres are exact.
        assert_eq!(t.sample(0.25, 0.25), [1.0, 0.0, 0.0, 1.0]);
        assert_eq!(t.sample(0.75, 0.25), [0.0, 1.0, 0.0, 1.0]);
        assert_eq!(t.sample(0.25, 0.75), [0.0, 0.0, 1.0, 1.0]);
        // Half-way between red and green: the mean; u wraps, v clamps.
        let mid = t.sample(0.5, 0.25);
        assert!((mid[0] - 0.5).abs() < 1e-6 && (mid[1] - 0.5).abs() < 1e-6 && mid[2] == 0.0);
        let wrap = t.sample(0.0, 0.25);
        assert!((wrap[0] - 0.5).abs() < 1e-6 && (wrap[1] - 0.5).abs() < 1e-6);
        assert_eq!(t.sample(1.25, -3.0), t.sample(0.25, 0.0));
        // The centre: the mean of all four.
        let c = t.sample(0.5, 0.5);
        for (k, want) in [0.5, 0.5, 0.5].into_iter().enumerate() {
            assert!((c[k] - want).abs() < 1e-6, "{c:?}");
        }
    }

    #[test]
    fn grey_palette_and_sixteen_bit_pngs_are_expanded() {
        let grey = png_bytes(1, 1, png::ColorType::Grayscale, png::BitDepth::Eight, &[51]);
        assert_eq!(
            Texture::from_png(&grey, "g").unwrap().texel(0, 0),
            [0.2, 0.2, 0.2, 1.0]
        );
        let deep = png_bytes(
            1,
            1,
            png::ColorType::Rgba,
            png::BitDepth::Sixteen,
            &[255, 255, 0, 0, 0, 0, 128, 0],
        );
        let t = Texture::from_png(&deep, "d").unwrap().texel(0, 0);
        assert_eq!(&t[..3], &[1.0, 0.0, 0.0]);
        assert!((t[3] - 128.0 / 255.0).abs() < 1e-6);
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, 2, 1);
            enc.set_color(png::ColorType::Indexed);
            enc.set_palette(vec![0, 0, 255, 255, 255, 0]);
            let mut wr = enc.write_header().unwrap();
            wr.write_image_data(&[1, 0]).unwrap();
        }
        let t = Texture::from_png(&out, "p").unwrap();
        assert_eq!(t.texel(0, 0), [1.0, 1.0, 0.0, 1.0]);
        assert_eq!(t.texel(1, 0), [0.0, 0.0, 1.0, 1.0]);
    }

    #[test]
    fn a_missing_or_damaged_file_is_refused_with_the_reason() {
        let e = Texture::load(Path::new("/nonexistent/print.png")).unwrap_err();
        assert!(matches!(e, TextureError::Read { .. }));
        assert!(e.to_string().contains("garment.texture") && e.to_string().contains("cannot read"));
        let good = png_bytes(4, 4, png::ColorType::Rgb, png::BitDepth::Eight, &[7; 48]);
        // Truncated, a flipped byte in the image data (CRC), not a PNG at all.
        let mut flipped = good.clone();
        let at = flipped.len() - 20;
        flipped[at] ^= 0xff;
        for bad in [
            &good[..good.len() / 2],
            &flipped[..],
            b"GIF89a not a png".as_slice(),
        ] {
            let e = Texture::from_png(bad, "bad.png").unwrap_err();
            assert!(matches!(e, TextureError::Decode { .. }), "{e}");
            assert!(e.to_string().contains("not a valid PNG"), "{e}");
        }
    }

    #[test]
    fn the_hula_print_has_its_motifs_where_drawn() {
        use print::*;
        let t = Texture::hula_print(256, 128);
        // A flower centre: first row, cell 0 centre at u = 0.5/8, v = 0.5/3 of the body.
        let (u0, v0) = (0.5 / FLOWERS_AROUND, 0.5 * HEM_BAND[0] / FLOWER_ROWS);
        assert_eq!(hula_texel(u0, v0), HEART);
        // Half-way between flowers of one row: the ground.
        assert_eq!(hula_texel(u0 + 0.5 / FLOWERS_AROUND, v0), GROUND);
        // The second row is shifted by half a cell.
        let v1 = 1.5 * HEM_BAND[0] / FLOWER_ROWS;
        assert_eq!(hula_texel(0.0, v1), HEART);
        assert_eq!(hula_texel(0.885, 0.95), GROUND);
        assert_eq!(hula_texel(0.3, 0.89), GOLD);
        assert_eq!(hula_texel(0.3, 0.855), PETAL);
        // The image samples the same function at texel centres; every colour is used.
        let count = |c: [f32; 4]| {
            (0..128)
                .flat_map(|y| (0..256).map(move |x| (x, y)))
                .filter(|&(x, y)| t.texel(x, y) == c)
                .count()
        };
        for c in [GROUND, PETAL, HEART, LEAF, GOLD] {
            assert!(count(c) > 50, "{c:?}");
        }
        assert!(count(GROUND) > count(PETAL));
    }
}
