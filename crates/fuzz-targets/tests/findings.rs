//! The findings of the third fuzzing session that have no better home than their target: each
//! replays its reproducer (fuzz/regressions/<target>/<finding>) through the target function,
//! whose properties (crate docs) panic on the defect it found.

#[test]
fn fuzz_flir_driver_carriage_return_inside_an_error_reply_is_one_line() {
    // fuzz/regressions/flir_driver/carriage_return_inside_an_error_reply: the unit answers
    // `pr` with `! Illegal Command Entered\r Illegal Command Entered\n` (a bare CR inside one
    // line). The driver's `Refused` error quoted it with the CR: two lines on a terminal.
    // Expected (the target's property, crate docs): every head error is one line naming the
    // device.
    sightline_fuzz_targets::flir_driver(include_bytes!(
        "../../../fuzz/regressions/flir_driver/carriage_return_inside_an_error_reply"
    ));
}

#[test]
fn fuzz_dxl_driver_velocity_limit_above_i32_max_is_refused_not_a_panic() {
    // fuzz/regressions/dxl_driver/velocity_limit_above_i32_max: a servo whose Velocity Limit
    // reads 0xFF000000; the first rate command panicked in `clamp` (negative bound). Expected:
    // refused at open (crates/ptu/tests/dxl.rs checks the message).
    sightline_fuzz_targets::dxl_driver(include_bytes!(
        "../../../fuzz/regressions/dxl_driver/velocity_limit_above_i32_max"
    ));
}

#[test]
fn fuzz_flir_driver_carriage_return_inside_an_unexpected_reply_is_one_line() {
    // fuzz/regressions/flir_driver/carriage_return_inside_an_unexpected_reply: the unit answers
    // `pr` with `*\r^&` (a bare CR inside one line); the out-of-step error quoted it with the CR.
    // Expected: one line naming the device (the CR written `\r`).
    sightline_fuzz_targets::flir_driver(include_bytes!(
        "../../../fuzz/regressions/flir_driver/carriage_return_inside_an_unexpected_reply"
    ));
}
