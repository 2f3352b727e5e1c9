//! Decode throughput of the reader on a synthetic 4096-face 128×128 RGB8 file (the size the
//! performance goal is stated for). Ignored by default; run with
//! `cargo test --release --test ptex_read_bench -- --ignored --nocapture`.

use std::io::Write;
use std::time::Instant;

use ptexpack::ptex::format::{
    DataType, Encoding, ExtHeader, FaceDataHeader, FaceInfo, Header, LevelInfo, Res, MAGIC,
};
use ptexpack::ptex::utils;
use ptexpack::ptex::{PtexReader, ReadOptions};

fn zlib(data: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    e.write_all(data).unwrap();
    e.finish().unwrap()
}

/// A minimal writer (one level, no meta data) for `nfaces` faces of `res`, RGB8 content that
/// compresses like painted texture: smooth gradients plus a little noise.
fn synth(nfaces: usize, res: Res) -> Vec<u8> {
    let (w, h) = (res.u(), res.v());
    let mut seed = 0x1234_5678_9abc_def0u64;
    let blocks: Vec<Vec<u8>> = (0..nfaces)
        .map(|f| {
            let mut img = Vec::with_capacity(w * h * 3);
            for y in 0..h {
                for x in 0..w {
                    seed ^= seed << 13;
                    seed ^= seed >> 7;
                    seed ^= seed << 17;
                    let n = (seed % 5) as f32 - 2.0;
                    let (u, v) = (x as f32 / w as f32, y as f32 / h as f32);
                    let t = f as f32 * 0.37;
                    img.push((128.0 + 100.0 * (3.1 * u + t).sin() * (2.3 * v).cos() + n) as u8);
                    img.push((128.0 + 90.0 * (4.3 * v - t).sin() + n) as u8);
                    img.push((60.0 + 120.0 * u * v + 20.0 * (t.sin()) + n) as u8);
                }
            }
            let mut planar = utils::interleaved_to_planar(&img, w * h, 3, 1);
            utils::encode_difference(&mut planar, DataType::U8);
            zlib(&planar)
        })
        .collect();
    let fis: Vec<u8> = (0..nfaces)
        .flat_map(|_| {
            FaceInfo {
                res,
                ..FaceInfo::default()
            }
            .encode()
        })
        .collect();
    let fi_z = zlib(&fis);
    let cd_z = zlib(&vec![128u8; nfaces * 3]);
    let fdh: Vec<u8> = blocks
        .iter()
        .flat_map(|b| {
            FaceDataHeader::new(b.len() as u32, Encoding::DiffZipped)
                .0
                .to_le_bytes()
        })
        .collect();
    let lh_z = zlib(&fdh);
    let level_size = lh_z.len() as u64 + blocks.iter().map(|b| b.len() as u64).sum::<u64>();
    let header = Header {
        magic: MAGIC,
        version: 1,
        meshtype: 1,
        datatype: 0,
        alphachan: -1,
        nchannels: 3,
        nlevels: 1,
        nfaces: nfaces as u32,
        extheadersize: 40,
        faceinfosize: fi_z.len() as u32,
        constdatasize: cd_z.len() as u32,
        levelinfosize: 16,
        minorversion: 4,
        leveldatasize: level_size,
        metadatazipsize: 0,
        metadatamemsize: 0,
    };
    let li = LevelInfo {
        leveldatasize: level_size,
        levelheadersize: lh_z.len() as u32,
        nfaces: nfaces as u32,
    };
    let mut out = header.encode().to_vec();
    let ext_at = out.len();
    out.extend_from_slice(&ExtHeader::default().encode());
    out.extend_from_slice(&fi_z);
    out.extend_from_slice(&cd_z);
    out.extend_from_slice(&li.encode());
    out.extend_from_slice(&lh_z);
    for b in &blocks {
        out.extend_from_slice(b);
    }
    out.extend_from_slice(&[0u8; 8]); // compatibility barrier
    let ext = ExtHeader {
        editdatapos: out.len() as u64,
        ..ExtHeader::default()
    };
    out[ext_at..ext_at + 40].copy_from_slice(&ext.encode());
    out
}

#[test]
#[ignore]
fn decode_throughput_4096_faces_128x128_rgb8() {
    let res = Res::new(7, 7);
    let t = Instant::now();
    let file = synth(4096, res);
    let texel_bytes = 4096 * res.size() * 3;
    println!(
        "synthetic file: {} bytes for {} bytes of texels (made in {:.1?})",
        file.len(),
        texel_bytes,
        t.elapsed()
    );
    let path = std::env::temp_dir().join("ptexpack_read_bench.ptx");
    std::fs::write(&path, &file).unwrap();
    let mem = PtexReader::from_bytes("bench.ptx", file, ReadOptions::default()).unwrap();
    let disk = PtexReader::open(&path).unwrap();
    let threads = rayon::current_num_threads();
    for (name, r) in [("memory", &mem), ("file", &disk)] {
        for _ in 0..3 {
            let t = Instant::now();
            let all = r.read_all_faces().unwrap();
            let s = t.elapsed().as_secs_f64();
            assert_eq!(all.len(), 4096);
            println!(
                "{name}: all faces on {threads} threads: {:.0} MB/s of texels ({s:.3} s)",
                texel_bytes as f64 / s / 1e6
            );
            let t = Instant::now();
            for f in 0..512 {
                std::hint::black_box(r.face_data(f).unwrap());
            }
            let s = t.elapsed().as_secs_f64();
            println!(
                "{name}: one thread: {:.0} MB/s",
                (512 * res.size() * 3) as f64 / s / 1e6
            );
        }
    }
    let _ = std::fs::remove_file(&path);
}
