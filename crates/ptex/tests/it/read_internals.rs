//! The reader internals (inflate, undifference, reduction order, tiled reductions), tested
//! through their `#[doc(hidden)]` exports.

use ptex::format::{DataType, FaceInfo, MeshType, Res};
use ptex::read::{
    deinterleave, inflate_exact, reduce_face, reduce_image, reduced, reduction_ids, FaceData,
    Reduction,
};
use ptex::utils::{self, PixelFormat};

fn pf(dt: DataType, n: usize) -> PixelFormat {
    PixelFormat {
        data_type: dt,
        nchannels: n,
        alpha: None,
    }
}

fn zlib(data: &[u8]) -> Vec<u8> {
    use std::io::Write;
    let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    e.write_all(data).unwrap();
    e.finish().unwrap()
}

#[test]
fn inflate_requires_the_exact_size() {
    let z = zlib(&[7u8; 1000]);
    assert_eq!(inflate_exact(&z, 1000, "t").unwrap(), vec![7u8; 1000]);
    assert!(inflate_exact(&z, 999, "t")
        .unwrap_err()
        .contains("more than"));
    assert!(inflate_exact(&z, 1001, "t")
        .unwrap_err()
        .contains("1000 bytes"));
    assert!(inflate_exact(&z[..z.len() - 3], 1000, "t").is_err());
    // A claim no deflate stream could meet is refused before inflating.
    assert!(inflate_exact(&z, usize::MAX / 2, "t")
        .unwrap_err()
        .contains("cannot inflate"));
}

#[test]
fn inflate_grows_past_the_initial_guess() {
    // 1 MiB of zeros compresses ~1000×: the buffer must grow several times.
    let z = zlib(&vec![0u8; 1 << 20]);
    assert_eq!(inflate_exact(&z, 1 << 20, "t").unwrap().len(), 1 << 20);
}

#[test]
fn deinterleave_undoes_planar_difference_across_channels() {
    // Two channels, two texels; the running sum continues from channel 0 into channel 1.
    let img = [10u8, 200, 20, 100]; // texel0 = (10,200), texel1 = (20,100)
    let mut planar = utils::interleaved_to_planar(&img, 2, 2, 1);
    utils::encode_difference(&mut planar, DataType::U8);
    let mut out = [0u8; 4];
    deinterleave(&mut planar, &mut out, 2, pf(DataType::U8, 2), true);
    assert_eq!(out, img);

    let img16: Vec<u8> = [1000u16, 65000, 3, 7, 9, 60000]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let mut planar = utils::interleaved_to_planar(&img16, 2, 3, 2);
    utils::encode_difference(&mut planar, DataType::U16);
    let mut out = vec![0u8; img16.len()];
    deinterleave(&mut planar, &mut out, 2, pf(DataType::U16, 3), true);
    assert_eq!(out, img16);

    let imgf: Vec<u8> = (0..24u8).collect(); // 3 texels × 2 channels × f32
    let mut planar = utils::interleaved_to_planar(&imgf, 3, 2, 4);
    let mut out = vec![0u8; 24];
    deinterleave(&mut planar, &mut out, 3, pf(DataType::F32, 2), false);
    assert_eq!(out, imgf);
}

/// The 8-bit difference decoding is the writer's encoding undone, at every channel count and
/// at lengths around the 16-byte vectors the running sum takes (and the planes' boundaries
/// inside them), on bytes that wrap; and 8-bit planes without it are the writer's planes
/// interleaved back.
#[test]
fn deinterleave_undoes_the_writers_8_bit_difference_coding() {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut byte = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 24) as u8
    };
    for n in 1..=6 {
        for ntex in [1, 2, 3, 5, 15, 16, 17, 31, 32, 33, 100, 1024, 1031] {
            let img: Vec<u8> = (0..ntex * n).map(|_| byte()).collect();
            for diff in [false, true] {
                let mut planar = utils::interleaved_to_planar(&img, ntex, n, 1);
                if diff {
                    utils::encode_difference(&mut planar, DataType::U8);
                }
                let mut out = vec![0u8; img.len()];
                deinterleave(&mut planar, &mut out, ntex, pf(DataType::U8, n), diff);
                assert_eq!(out, img, "{n} channels, {ntex} texels, diff {diff}");
            }
        }
    }
}

#[test]
fn reduction_order_is_stable_and_counts_constant_faces_as_one() {
    let mk = |u, v, flags| FaceInfo {
        res: Res::new(u, v),
        flags,
        ..FaceInfo::default()
    };
    let fis = [
        mk(3, 3, 0),
        mk(5, 5, 1),
        mk(2, 4, 0),
        mk(3, 4, 0),
        mk(0, 0, 0),
    ];
    // keys: 3, 1, 2, 3, 0 → order 0, 3, 2, 1, 4
    assert_eq!(reduction_ids(&fis), vec![0, 3, 2, 1, 4]);
}

#[test]
fn tiled_reduction_matches_reducing_the_assembled_image() {
    let p = pf(DataType::U8, 1);
    // 8×4 face in 2×2 tiles of 4×2: tiles 1–3 the same constant, tile 0 a ramp.
    let tres = Res::new(2, 1);
    let mut tiles = Vec::new();
    for t in 0..4u8 {
        tiles.push(if t >= 1 {
            FaceData::Constant {
                res: tres,
                pixel: vec![9],
            }
        } else {
            FaceData::Packed {
                res: tres,
                data: (0..8).map(|i| i * 13 + t * 50).collect(),
            }
        });
    }
    let face = FaceData::Tiled {
        res: Res::new(3, 2),
        tile_res: tres,
        tiles,
    };
    let full = face.to_vec(1);
    for (i, &t) in full.iter().enumerate() {
        assert_eq!(face.texel(i % 8, i / 8, 1), Some(&[t][..]));
    }
    assert_eq!(face.texel(8, 0, 1), None);
    for how in [Reduction::U, Reduction::V] {
        let r = reduce_face(face.clone(), how, p, MeshType::Quad).unwrap();
        let expect = reduce_image(&full, Res::new(3, 2), how, p).unwrap();
        assert_eq!(r.res(), reduced(Res::new(3, 2), how));
        assert_eq!(r.to_vec(1), expect);
        // Where all source tiles of a new tile are that constant it stays constant.
        match &r {
            FaceData::Tiled { tiles, .. } => assert!(tiles.iter().any(|t| t.is_constant())),
            _ => panic!("expected tiled"),
        }
    }
    // All tiles the same constant → a constant face once it is one tile.
    let c = FaceData::Tiled {
        res: Res::new(2, 1),
        tile_res: Res::new(1, 1),
        tiles: vec![
            FaceData::Constant {
                res: Res::new(1, 1),
                pixel: vec![4],
            };
            2
        ],
    };
    let r = reduce_face(c, Reduction::U, p, MeshType::Quad).unwrap();
    assert_eq!(
        r,
        FaceData::Constant {
            res: Res::new(1, 1),
            pixel: vec![4]
        }
    );
}
