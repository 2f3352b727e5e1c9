//! Debug images (src/output/images.rs): written, read back with the image and exr crates, and
//! every pixel compared with its texel (slice 0 at the top, v = 0 at the bottom of a slice).

use std::io::Cursor;

use exr::prelude::f16;
use ptexpack::output::{debug_images, TexelFormat, TextureArray};
use testkit::pattern;

use pattern::pattern;

fn texture(format: TexelFormat, width: u32, height: u32, layers: u32, levels: u32) -> TextureArray {
    let mut t = TextureArray {
        format,
        width,
        height,
        layers,
        alpha_premultiplied: false,
        levels: Vec::new(),
    };
    for l in 0..levels {
        let (w, h) = t.level_size(l);
        let n = (w * h * layers) as usize;
        let data = match format {
            // Finite floats (random bits would include NaNs, which compare unequal).
            TexelFormat::Rgba16Float | TexelFormat::Rg16Float => (0..n * format.channels())
                .flat_map(|i| {
                    f16::from_f32((i as f32 * 0.37 + l as f32).sin() * 100.0)
                        .to_bits()
                        .to_le_bytes()
                })
                .collect(),
            TexelFormat::Rgba32Float | TexelFormat::Rg32Float => (0..n * format.channels())
                .flat_map(|i| ((i as f32 * 0.37 + l as f32).sin() * 1e5).to_le_bytes())
                .collect(),
            _ => pattern(n * format.bytes(), l + 17 * format.vk_format()),
        };
        t.levels.push(data);
    }
    t
}

/// The texel bytes shown at image pixel (x, y) of level `l`.
fn texel(t: &TextureArray, l: u32, x: u32, y: u32) -> &[u8] {
    let (w, h) = t.level_size(l);
    let (slice, r) = (y / h, y % h);
    let v = h - 1 - r; // image rows go down, v goes up
    let tb = t.format.bytes();
    let i = (((slice * h + v) * w + x) as usize) * tb;
    &t.levels[l as usize][i..i + tb]
}

fn check(t: &TextureArray) {
    let images = debug_images(t).unwrap();
    assert_eq!(images.len(), t.levels.len());
    assert_eq!(debug_images(t).unwrap(), images, "deterministic");
    for (l, img) in images.iter().enumerate() {
        let l = l as u32;
        let (w, h) = t.level_size(l);
        assert_eq!(img.level, l);
        assert_eq!((img.width, img.height), (w, h * t.layers));
        let float = t.format.is_float();
        assert_eq!(img.extension, if float { "exr" } else { "png" });
        assert_eq!(
            img.file_name("c2_discard"),
            format!("c2_discard.level{l}.{}", img.extension)
        );
        if float {
            check_exr(t, l, &img.bytes);
        } else {
            check_png(t, l, &img.bytes);
        }
    }
}

fn check_png(t: &TextureArray, l: u32, bytes: &[u8]) {
    let img = image::load_from_memory_with_format(bytes, image::ImageFormat::Png).unwrap();
    let (w, h) = t.level_size(l);
    assert_eq!((img.width(), img.height()), (w, h * t.layers));
    for y in 0..img.height() {
        for x in 0..img.width() {
            let want = texel(t, l, x, y);
            match (&img, t.format) {
                (image::DynamicImage::ImageLuma8(i), TexelFormat::R8Unorm) => {
                    assert_eq!(i.get_pixel(x, y).0, [want[0]])
                }
                // Grey arrays as grey + alpha.
                (image::DynamicImage::ImageLumaA8(i), TexelFormat::Rg8Unorm) => {
                    assert_eq!(i.get_pixel(x, y).0, [want[0], want[1]])
                }
                (
                    image::DynamicImage::ImageRgba8(i),
                    TexelFormat::Rgba8Unorm | TexelFormat::Rgba8Srgb,
                ) => assert_eq!(&i.get_pixel(x, y).0[..], want),
                (image::DynamicImage::ImageRgba16(i), TexelFormat::Rgba16Unorm) => {
                    let want: Vec<u16> = want
                        .chunks_exact(2)
                        .map(|c| u16::from_le_bytes([c[0], c[1]]))
                        .collect();
                    assert_eq!(&i.get_pixel(x, y).0[..], &want[..]);
                }
                (other, f) => panic!("{f:?} became {:?}", other.color()),
            }
        }
    }
}

fn check_exr(t: &TextureArray, l: u32, bytes: &[u8]) {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .unwrap();
    let layer = &image.layer_data;
    let (w, h) = t.level_size(l);
    assert_eq!(layer.size, Vec2(w as usize, (h * t.layers) as usize));
    // Channels come sorted by name: A, B, G, R.
    let names: Vec<String> = layer
        .channel_data
        .list
        .iter()
        .map(|c| c.name.to_string())
        .collect();
    assert_eq!(names, ["A", "B", "G", "R"]);
    for (ci, ch) in layer.channel_data.list.iter().enumerate() {
        let comp = 3 - ci; // A=3, B=2, G=1, R=0
                           // Grey arrays (value, alpha role) show as R = G = B = value, A.
        let comp = match t.format.channels() {
            2 => usize::from(comp == 3),
            _ => comp,
        };
        for y in 0..h * t.layers {
            for x in 0..w {
                let i = (y * w + x) as usize;
                let want = texel(t, l, x, y);
                match (&ch.sample_data, t.format) {
                    (FlatSamples::F16(s), TexelFormat::Rgba16Float | TexelFormat::Rg16Float) => {
                        let b = &want[comp * 2..comp * 2 + 2];
                        assert_eq!(s[i].to_bits(), u16::from_le_bytes([b[0], b[1]]));
                    }
                    (FlatSamples::F32(s), TexelFormat::Rgba32Float | TexelFormat::Rg32Float) => {
                        let b = &want[comp * 4..comp * 4 + 4];
                        assert_eq!(s[i].to_bits(), u32::from_le_bytes(b.try_into().unwrap()));
                    }
                    (_, f) => panic!("{f:?}: wrong EXR sample type"),
                }
            }
        }
    }
}

#[test]
fn every_format_reads_back_texel_exact() {
    for format in TexelFormat::UNCOMPRESSED {
        check(&texture(format, 8, 4, 3, 4));
        // Corner-sampled and one slice.
        check(&texture(format, 5, 3, 1, 3));
    }
}

#[test]
fn slice_zero_is_on_top_and_v_zero_at_the_bottom() {
    // R8, 1×2 texels, 2 slices: slice s row v holds 10·s + v.
    let t = TextureArray {
        format: TexelFormat::R8Unorm,
        width: 1,
        height: 2,
        layers: 2,
        alpha_premultiplied: false,
        levels: vec![vec![0, 1, 10, 11], vec![50, 60]],
    };
    let images = debug_images(&t).unwrap();
    let img = image::load_from_memory(&images[0].bytes)
        .unwrap()
        .to_luma8();
    assert_eq!(img.into_raw(), [1, 0, 11, 10]);
    let img = image::load_from_memory(&images[1].bytes)
        .unwrap()
        .to_luma8();
    assert_eq!(img.into_raw(), [50, 60]);
}

#[test]
fn invalid_textures_are_errors() {
    let mut t = texture(TexelFormat::Rgba8Unorm, 4, 4, 2, 2);
    t.levels[1].push(0);
    assert!(debug_images(&t).is_err());
}
