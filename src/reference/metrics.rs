//! Image metrics (DESIGN.md §7.3).
