//! Inputs are bounded and checked: long lines, sizes, plans, calibrations, time columns.
