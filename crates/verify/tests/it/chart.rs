//! The charts' number and byte labels and their logarithmic ranges.

use verify::chart::{fmt_bytes, fmt_num, log_range};

#[test]
fn numbers_and_bytes_read_as_written() {
    assert_eq!(fmt_num(0.0), "0");
    assert_eq!(fmt_num(0.012345), "0.0123");
    assert_eq!(fmt_num(1.0), "1");
    assert_eq!(fmt_num(250.0), "250");
    assert_eq!(fmt_num(0.0001), "1.0e-4");
    assert_eq!(fmt_bytes(512.0), "512 B");
    assert_eq!(fmt_bytes(1536.0), "1.5 KiB");
    assert_eq!(fmt_bytes(3.0 * 1024.0 * 1024.0), "3 MiB");
}

#[test]
fn log_ranges_hold_every_point_and_a_floor_for_zeros() {
    let (a, b, floor) = log_range([0.01, 0.1, 0.0].into_iter());
    assert!(
        a > 0.0 && a < floor && floor < 0.01 && b > 0.1,
        "{a} {b} {floor}"
    );
    // One value: a range around it at least a factor of 4 wide.
    let (a, b, floor) = log_range([2.0].into_iter());
    assert!(a < 2.0 && b > 2.0 && b / a >= 4.0 - 1e-9 && floor == 2.0);
    // Nothing positive still gives a usable range.
    let (a, b, _) = log_range(std::iter::empty());
    assert!(a > 0.0 && b > a);
}
