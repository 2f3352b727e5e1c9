//! The texel arithmetic shared by the reader and the writer: half floats, differencing,
//! reductions.

use ptex::format::{DataType, Res};
use ptex::utils::{
    decode_difference, encode_difference, f32_to_half, half_to_f32, reduce, reduce_u, reduce_v,
    PixelFormat,
};

#[test]
fn half_round_trips_every_finite_value() {
    for h in 0..=0xffffu16 {
        let f = half_to_f32(h);
        if f.is_nan() {
            continue;
        }
        // -0.0 maps to +0 by the reference rule.
        let expect = if h == 0x8000 { 0 } else { h };
        assert_eq!(f32_to_half(f), expect, "half {h:#06x} -> {f}");
    }
}

#[test]
fn half_rounds_ties_up() {
    // 1 + 2^-11 lies exactly between two halves (1.0 and 1 + 2^-10): the reference rounds up.
    assert_eq!(f32_to_half(1.0 + 1.0 / 2048.0), 0x3c01);
    assert_eq!(f32_to_half(1.0e6), 0x7c00);
    assert_eq!(f32_to_half(65520.0), 0x7c00); // carry into the exponent reaches inf
}

#[test]
fn difference_round_trip() {
    let orig: Vec<u8> = (0..200u32).map(|i| (i * 37 % 251) as u8).collect();
    for dt in [DataType::U8, DataType::U16] {
        let mut d = orig.clone();
        encode_difference(&mut d, dt);
        decode_difference(&mut d, dt);
        assert_eq!(d, orig);
    }
}

#[test]
fn reduce_u8_floors() {
    let pf = PixelFormat {
        data_type: DataType::U8,
        nchannels: 1,
        alpha: None,
    };
    let src = [1u8, 2, 3, 5];
    assert_eq!(reduce(&src, Res::new(1, 1), pf), vec![2]); // 11 >> 2
    assert_eq!(reduce_u(&src, Res::new(1, 1), pf), vec![1, 4]);
    assert_eq!(reduce_v(&src, Res::new(1, 1), pf), vec![2, 3]);
}
