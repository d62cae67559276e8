//! The scenario embedded in the firmware: [`STEPS`] controller inputs written by `build.rs`
//! (inside points, projected points, unreachable references, NaN, infinite and non-unit
//! quaternions, current spikes).

use firmware_sim::controller::StepInput;

/// The build script's output: [`STEPS`] records of [`RECORD_BYTES`] bytes.
const BYTES: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/scenario.bin"));

/// Bytes per step: 11 little-endian `f32` (attitude, reference, currents).
pub const RECORD_BYTES: usize = 44;

/// Number of steps in the scenario.
pub const STEPS: usize = BYTES.len() / RECORD_BYTES;

/// The control period the scenario was sampled at, seconds.
pub const PERIOD_S: f32 = 0.025;

/// The scenario's inputs, in order.
pub fn inputs() -> impl Iterator<Item = StepInput> {
    BYTES.chunks_exact(RECORD_BYTES).map(decode)
}

/// One record; the layout is fixed by `build.rs`.
fn decode(record: &[u8]) -> StepInput {
    let mut v = [0.0f32; RECORD_BYTES / 4];
    for (value, word) in v.iter_mut().zip(record.chunks_exact(4)) {
        *value = word.try_into().map_or(f32::NAN, f32::from_le_bytes);
    }
    let [w0, x0, y0, z0, w1, x1, y1, z1, i1, i2, i3] = v;
    StepInput {
        base_attitude: [w0, x0, y0, z0],
        reference: [w1, x1, y1, z1],
        currents_ma: [i1, i2, i3],
    }
}
