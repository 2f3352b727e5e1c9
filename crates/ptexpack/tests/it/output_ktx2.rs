//! KTX2 writer (src/output/ktx2.rs) checked with an independent reader, the `ktx2` crate 0.5:
//! header, level index, DFD, key/value data and the texels of every level and layer.

use ptexpack::output::{
    write_ktx2, Ktx2Options, OutputErrorKind, Supercompression, TexelFormat, TextureArray,
};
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
        let n = (w * h * layers) as usize * format.bytes();
        t.levels.push(pattern(n, l * 7919 + format.vk_format()));
    }
    t
}

fn lcm4(n: u64) -> u64 {
    match n {
        1 | 2 | 4 => 4,
        8 => 8,
        16 => 16,
        _ => unreachable!(),
    }
}

/// Everything a reader sees, checked against what was written.
fn check(t: &TextureArray, options: &Ktx2Options) {
    let bytes = write_ktx2(t, options).expect("valid texture");
    let reader = ktx2::Reader::new(&bytes[..]).expect("ktx2 reader accepts the file");
    let h = reader.header();
    assert_eq!(h.format, ktx2::Format::new(t.format.vk_format()));
    assert!(h.format.is_some(), "{:?} is a known VkFormat", t.format);
    assert_eq!(h.type_size, t.format.component_bytes());
    assert_eq!((h.pixel_width, h.pixel_height), (t.width, t.height));
    assert_eq!(h.pixel_depth, 0);
    assert_eq!(h.layer_count, t.layers);
    assert_eq!(h.face_count, 1);
    assert_eq!(h.level_count as usize, t.levels.len());
    let zstd = matches!(options.supercompression, Supercompression::Zstd { .. });
    assert_eq!(
        h.supercompression_scheme,
        if zstd {
            Some(ktx2::SupercompressionScheme::Zstandard)
        } else {
            None
        }
    );
    assert_eq!((h.index.sgd_byte_offset, h.index.sgd_byte_length), (0, 0));
    assert!(reader.supercompression_global_data().is_empty());
    // Sections follow one another: header, level index, DFD, KVD.
    let level_index_end = 80 + 24 * t.levels.len() as u32;
    assert_eq!(h.index.dfd_byte_offset, level_index_end);
    assert_eq!(
        h.index.kvd_byte_offset,
        h.index.dfd_byte_offset + h.index.dfd_byte_length
    );
    assert_eq!(h.index.kvd_byte_length % 4, 0);

    // Level index: raw entries, to check placement.
    let entries: Vec<(u64, u64, u64)> = (0..t.levels.len())
        .map(|l| {
            let e = &bytes[80 + 24 * l..80 + 24 * (l + 1)];
            let u = |i: usize| u64::from_le_bytes(e[i * 8..i * 8 + 8].try_into().unwrap());
            (u(0), u(1), u(2))
        })
        .collect();
    let data_start = (h.index.kvd_byte_offset + h.index.kvd_byte_length) as u64;
    // Smallest level first in the file, each after the previous, the largest last.
    let mut prev_end = data_start;
    for l in (0..t.levels.len()).rev() {
        let (off, len, ulen) = entries[l];
        assert!(off >= prev_end, "level {l} overlaps the previous data");
        if zstd {
            assert_eq!(off, prev_end, "no padding between supercompressed levels");
        } else {
            let align = lcm4(t.format.bytes() as u64);
            assert_eq!(off % align, 0, "level {l} aligned to {align}");
            assert!(off - prev_end < align, "padding is minimal");
            assert_eq!(len, ulen);
            assert!(bytes[prev_end as usize..off as usize]
                .iter()
                .all(|&b| b == 0));
        }
        assert_eq!(ulen, t.levels[l].len() as u64);
        prev_end = off + len;
    }
    assert_eq!(
        prev_end,
        bytes.len() as u64,
        "the largest level ends the file"
    );

    // Content, level by level and layer by layer.
    let levels: Vec<_> = reader.levels().collect();
    assert_eq!(levels.len(), t.levels.len());
    for (l, level) in levels.iter().enumerate() {
        let data = if zstd {
            zstd::stream::decode_all(level.data).expect("level is one zstd frame")
        } else {
            level.data.to_vec()
        };
        assert_eq!(level.uncompressed_byte_length, data.len() as u64);
        assert_eq!(data, t.levels[l], "level {l} round trip");
        let (w, hh) = t.level_size(l as u32);
        let layer_bytes = (w * hh) as usize * t.format.bytes();
        assert_eq!(data.len(), layer_bytes * t.layers as usize);
        for s in 0..t.layers as usize {
            assert_eq!(
                &data[s * layer_bytes..(s + 1) * layer_bytes],
                &t.levels[l][s * layer_bytes..(s + 1) * layer_bytes]
            );
        }
    }

    // DFD: as the reader parses it, and byte-identical to the one the ktx2 crate derives from
    // the format (its table follows the Khronos dfdutils).
    let dfd = reader.basic_dfd().expect("a basic DFD block");
    assert_eq!(reader.dfd_blocks().len(), 1);
    assert_eq!(dfd.color_model, Some(ktx2::ColorModel::RGBSDA));
    assert_eq!(dfd.color_primaries, Some(ktx2::ColorPrimaries::BT709));
    assert_eq!(
        dfd.transfer_function,
        Some(if t.format.is_srgb() {
            ktx2::TransferFunction::SRGB
        } else {
            ktx2::TransferFunction::Linear
        })
    );
    assert_eq!(dfd.sample_information.len(), t.format.channels());
    assert_eq!(dfd.bytes_planes[0] as usize, t.format.bytes());
    assert_eq!(reader.is_alpha_premultiplied(), Some(t.alpha_premultiplied));
    let format = ktx2::Format::new(t.format.vk_format()).unwrap();
    let (expected, type_size) =
        ktx2::dfd::Basic::from_format_with(format, t.alpha_premultiplied, None, None, None)
            .expect("ktx2 crate knows the format");
    assert_eq!(type_size, t.format.component_bytes());
    assert_eq!(dfd, &expected, "{:?}", t.format);
    let block =
        &bytes[h.index.dfd_byte_offset as usize + 4..][..h.index.dfd_byte_length as usize - 4];
    assert_eq!(
        block,
        &ktx2::dfd::Block::Basic(expected).to_vec()[..],
        "DFD bytes for {:?}",
        t.format
    );

    // Key/value data: sorted, NUL-terminated values.
    let kv: Vec<(&str, &[u8])> = reader.key_value_data().collect();
    let keys: Vec<&str> = kv.iter().map(|e| e.0).collect();
    assert_eq!(keys, ["KTXorientation", "KTXwriter"]);
    assert_eq!(kv[0].1, b"ru\0");
    assert_eq!(
        reader.writer(),
        Some(concat!("ptexpack ", env!("CARGO_PKG_VERSION"), "\0"))
    );

    // Deterministic.
    assert_eq!(write_ktx2(t, options).unwrap(), bytes);
}

#[test]
fn every_format_round_trips_uncompressed_and_zstd() {
    for format in TexelFormat::UNCOMPRESSED {
        // Full chain of a non-square power-of-two class, 3 slices.
        let t = texture(format, 16, 4, 3, 5);
        check(&t, &Ktx2Options::default());
        check(
            &t,
            &Ktx2Options {
                supercompression: Supercompression::Zstd { level: 19 },
            },
        );
    }
}

#[test]
fn corner_sampled_and_partial_chains() {
    // Purnomo level 0 is (2^u + 1) × (2^v + 1); level l ≥ 1 is w >> l (DESIGN.md §4.2).
    let t = texture(TexelFormat::Rgba16Float, 5, 3, 2, 3);
    assert_eq!(t.level_size(1), (2, 1));
    assert_eq!(t.level_size(2), (1, 1));
    check(&t, &Ktx2Options::default());
    // One level only, one slice; a 1×1 texture.
    check(
        &texture(TexelFormat::Rgba8Srgb, 8, 8, 1, 1),
        &Ktx2Options::default(),
    );
    check(
        &texture(TexelFormat::R8Unorm, 1, 1, 1, 1),
        &Ktx2Options::default(),
    );
    // Premultiplied alpha sets the DFD flag.
    let mut p = texture(TexelFormat::Rgba8Unorm, 4, 4, 2, 3);
    p.alpha_premultiplied = true;
    check(&p, &Ktx2Options::default());
    check(
        &p,
        &Ktx2Options {
            supercompression: Supercompression::Zstd { level: 1 },
        },
    );
}

#[test]
fn zstd_makes_smaller_files_of_smooth_data() {
    let mut t = texture(TexelFormat::Rgba32Float, 32, 32, 4, 6);
    for level in &mut t.levels {
        for (i, c) in level.chunks_exact_mut(4).enumerate() {
            c.copy_from_slice(&((i % 97) as f32 / 97.0).to_le_bytes());
        }
    }
    let plain = write_ktx2(&t, &Ktx2Options::default()).unwrap();
    let packed = write_ktx2(
        &t,
        &Ktx2Options {
            supercompression: Supercompression::Zstd { level: 19 },
        },
    )
    .unwrap();
    assert!(
        packed.len() * 4 < plain.len(),
        "{} vs {}",
        packed.len(),
        plain.len()
    );
    check(
        &t,
        &Ktx2Options {
            supercompression: Supercompression::Zstd { level: 19 },
        },
    );
}

#[test]
fn invalid_textures_are_errors_not_panics() {
    let good = texture(TexelFormat::Rgba8Unorm, 8, 4, 2, 4);
    assert!(write_ktx2(&good, &Ktx2Options::default()).is_ok());
    let cases: Vec<(TextureArray, &str)> = vec![
        (
            TextureArray {
                width: 0,
                ..good.clone()
            },
            "at least 1",
        ),
        (
            TextureArray {
                layers: 0,
                ..good.clone()
            },
            "at least 1",
        ),
        (
            TextureArray {
                levels: vec![],
                ..good.clone()
            },
            "0 levels given",
        ),
        (
            {
                let mut t = good.clone();
                t.levels.push(vec![0; 8]);
                t
            },
            "5 levels given; a 8×4 texture has 1 to 4",
        ),
        (
            {
                let mut t = good.clone();
                t.levels[1].pop();
                t
            },
            "level 1 holds 63 bytes; 2 layers of 4×2",
        ),
        (
            TextureArray {
                format: TexelFormat::Rgba16Float,
                ..good.clone()
            },
            "level 0 holds 256 bytes",
        ),
        (
            TextureArray {
                width: u32::MAX,
                height: u32::MAX,
                layers: u32::MAX,
                format: TexelFormat::Rgba32Float,
                levels: vec![vec![]],
                alpha_premultiplied: false,
            },
            "more than 2^64",
        ),
    ];
    for (t, msg) in cases {
        match write_ktx2(&t, &Ktx2Options::default()) {
            Ok(_) => panic!("accepted, expected error {msg:?}"),
            Err(e) => {
                assert!(matches!(e.kind, OutputErrorKind::InvalidTexture(_)));
                assert!(e.file.is_none());
                let text = e.to_string();
                assert!(text.contains(msg), "{text:?} should contain {msg:?}");
                assert!(e
                    .in_file("out/c0.ktx2")
                    .to_string()
                    .starts_with("out/c0.ktx2: "));
            }
        }
    }
    for level in [0, 23, -1] {
        let e = write_ktx2(
            &good,
            &Ktx2Options {
                supercompression: Supercompression::Zstd { level },
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("zstd level"), "{e}");
    }
}

/// The streamed zstd writer (levels read back from a staged file of the uncompressed layout,
/// compressed in chunks) makes the bytes of the in-memory one: smooth and noisy levels larger
/// than its 1 MiB chunks, at fast and at slow levels.
#[test]
fn zstd_from_a_staged_file_writes_the_in_memory_bytes() {
    use std::os::unix::fs::FileExt;
    let dir = testkit::Scratch::new("ktx2-zstd-staged");
    let mut t = texture(TexelFormat::Rgba8Unorm, 512, 256, 12, 10);
    // Level 0 half smooth (long matches), half the noise pattern.
    let half = t.levels[0].len() / 2;
    for (i, b) in t.levels[0][..half].iter_mut().enumerate() {
        *b = ((i / 4) % 251) as u8;
    }
    assert!(t.levels[0].len() > 3 << 20);
    let layout = ptexpack::output::ktx2_layout(&t).unwrap();
    let raw = std::fs::File::options()
        .read(true)
        .write(true)
        .create(true)
        .truncate(true)
        .open(dir.0.join("raw"))
        .unwrap();
    for (l, data) in t.levels.iter().enumerate() {
        raw.write_all_at(data, layout.level_offsets[l]).unwrap();
    }
    let shape = TextureArray {
        levels: vec![Vec::new(); t.levels.len()],
        ..t.clone()
    };
    for level in [1, 3, 12, 19, 22] {
        let want = write_ktx2(
            &t,
            &Ktx2Options {
                supercompression: Supercompression::Zstd { level },
            },
        )
        .unwrap();
        let path = dir.0.join(format!("z{level}.ktx2"));
        let out = std::fs::File::create(&path).unwrap();
        let n = ptexpack::output::write_ktx2_zstd_from(&shape, level, &raw, &out).unwrap();
        drop(out);
        let got = std::fs::read(&path).unwrap();
        assert_eq!(n, got.len() as u64, "zstd {level}");
        assert!(
            got == want,
            "zstd {level}: {} vs {} bytes",
            got.len(),
            want.len()
        );
    }
}
