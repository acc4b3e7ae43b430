//! The deployable ACC controller as a C-callable static library: the sensor guard, the integer
//! policy and the safety envelope of `acc-core`, behind four functions (see
//! `include/acc_controller.h`). No heap and no global state: the controller lives in storage the
//! caller provides. The policy shape is fixed at build time (`ACC_HIDDEN`, default 16); the
//! weights come from a quantised model file given to `acc_controller_init`, which copies them
//! into the storage. Built with `ACC_MODEL=path.q8.accp` instead, the library holds that model
//! as a `static` (flash): the storage keeps only the guard's state, and `acc_controller_init`
//! takes no model. The layers multiply
//! on the target's kernel (acc-kernels: feature `dsp` on Cortex-M4, `thumb1` on Cortex-M0;
//! neither, acc-core's portable reference), which gives the same integers.
//!
//! Every function checks its pointers and the storage before touching them, and returns an
//! error code; a NaN, infinite or out-of-range reading goes through the sensor guard exactly as
//! in Rust (`acc_core::guard::frame_of`), so the step never traps.
#![no_std]
#![deny(unsafe_op_in_unsafe_fn, missing_docs)]

use core::{mem, ptr};

#[cfg(not(acc_builtin_model))]
use acc_core::quant::QActor;
use acc_core::{
    controller,
    envelope::{Envelope, Watch},
    guard::{Guard, SensorFrame, to_milli},
    observation::Window,
};

mod shape {
    #![allow(clippy::all)]
    include!(concat!(env!("OUT_DIR"), "/shape.rs"));
}
use shape::H1;
#[cfg(not(acc_builtin_model))]
use shape::{H2, IN};

/// Success.
pub const ACC_OK: i32 = 0;
/// A pointer argument is null.
pub const ACC_ERR_NULL: i32 = -1;
/// The storage is too small or not 8-byte aligned (see `acc_controller_size`).
pub const ACC_ERR_STORAGE: i32 = -2;
/// The model file is corrupt or not a quantised (integer) model.
pub const ACC_ERR_MODEL: i32 = -3;
/// The model's shape is not the one this library was built for.
pub const ACC_ERR_SHAPE: i32 = -4;
/// The storage does not hold an initialised controller.
pub const ACC_ERR_UNINIT: i32 = -5;

/// Marks initialised storage ("ACC1").
const MAGIC: u32 = 0x3143_4341;

/// What the caller's storage holds.
#[repr(C)]
struct State {
    magic: u32,
    envelope: Option<Watch>,
    guard: Guard,
    /// The readings and the command the policy's observation layout keeps between steps.
    window: Window<i32>,
    /// The decoded model (a library with a built-in model keeps it in flash instead).
    #[cfg(not(acc_builtin_model))]
    policy: QActor<H1, H2, IN>,
}

/// What one step did, for the caller's diagnostics (`acc_report_t`).
#[repr(C)]
pub struct Report {
    /// Channels flagged invalid (or NaN/inf) and held.
    pub held: u8,
    /// Channels saturated into range.
    pub saturated: u8,
    /// Readings rejected as implausible.
    pub implausible: u8,
    /// 1 when the guard's fallback replaced the policy.
    pub safe_action: u8,
    /// 1 when the safety envelope lowered the command.
    pub envelope: u8,
}

/// Bytes of storage a controller needs (8-byte aligned).
#[unsafe(no_mangle)]
pub extern "C" fn acc_controller_size() -> usize {
    mem::size_of::<State>()
}

/// Hidden width this library serves (both layers).
#[unsafe(no_mangle)]
pub extern "C" fn acc_controller_hidden() -> usize {
    H1
}

/// Initialises a controller in `storage` from a quantised model file, with the safety envelope
/// on (`envelope != 0`, the deployed default) or off. A library with a built-in model takes no
/// model: `model` must be null and `model_len` 0 (else `ACC_ERR_MODEL`).
///
/// # Safety
/// `storage` must be valid for writes of `storage_len` bytes, and `model` (when not null) for
/// reads of `model_len` bytes, for the duration of the call.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn acc_controller_init(
    storage: *mut u8,
    storage_len: usize,
    model: *const u8,
    model_len: usize,
    envelope: i32,
) -> i32 {
    if storage.is_null() {
        return ACC_ERR_NULL;
    }
    #[cfg(acc_builtin_model)]
    if !model.is_null() || model_len != 0 {
        return ACC_ERR_MODEL;
    }
    #[cfg(not(acc_builtin_model))]
    if model.is_null() {
        return ACC_ERR_NULL;
    }
    if storage_len < mem::size_of::<State>() || !(storage as usize).is_multiple_of(mem::align_of::<State>()) {
        return ACC_ERR_STORAGE;
    }
    #[cfg(not(acc_builtin_model))]
    // SAFETY: the caller promises `model_len` readable bytes at `model`, which is not null.
    let bytes = unsafe { core::slice::from_raw_parts(model, model_len) };
    #[cfg(not(acc_builtin_model))]
    match acc_core::model::read_header(bytes) {
        Ok(h) if h.shape != QActor::<H1, H2, IN>::SHAPE => return ACC_ERR_SHAPE,
        Ok(_) => {}
        Err(_) => return ACC_ERR_MODEL,
    }
    let state = storage.cast::<State>();
    // SAFETY: `state` is non-null, aligned and points to at least size_of::<State>() writable
    // bytes (checked above). All-zero bytes are a valid `QMlp` (integers and bools only); the
    // `Option<Watch>`, the guard and the window are written before any reference to the state
    // exists (the window again once the model's layout is known).
    unsafe {
        ptr::write_bytes(storage, 0, mem::size_of::<State>());
        ptr::addr_of_mut!((*state).envelope).write((envelope != 0).then_some(Watch::new(Envelope::DEFAULT)));
        ptr::addr_of_mut!((*state).guard).write(Guard::new());
        ptr::addr_of_mut!((*state).window).write(Window::new(acc_core::observation::Layout::PAPER));
    }
    // SAFETY: every field is now initialised; the caller gave us exclusive use of the storage.
    let s = unsafe { &mut *state };
    #[cfg(not(acc_builtin_model))]
    if s.policy.decode_into(bytes).is_err() {
        return ACC_ERR_MODEL;
    }
    #[cfg(not(acc_builtin_model))]
    let layout = s.policy.observation;
    #[cfg(acc_builtin_model)]
    let layout = shape::POLICY.observation;
    s.window = Window::new(layout);
    s.magic = MAGIC;
    ACC_OK
}

/// 1 when the library holds its model (built with `ACC_MODEL`), 0 when `acc_controller_init`
/// takes one.
#[unsafe(no_mangle)]
pub extern "C" fn acc_controller_builtin_model() -> i32 {
    i32::from(cfg!(acc_builtin_model))
}

/// One control step: readings in SI units (m/s, m/s, m), `valid` a bit mask of the channels the
/// sensors flag valid (bit 0 ego speed, bit 1 lead speed, bit 2 gap; a NaN or infinite reading is
/// invalid whatever its bit). Writes the commanded acceleration (mm/s², within ±2000) and, if
/// `report` is not null, what the guard and the envelope did.
///
/// # Safety
/// `storage` must be the storage given to a successful `acc_controller_init` (or zeroed memory,
/// which is refused), valid for reads and writes of `acc_controller_size()` bytes; `accel_mm_s2`
/// must be valid for a write; `report` null or valid for a write.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn acc_controller_step(
    storage: *mut u8,
    v: f32,
    v_lead: f32,
    gap: f32,
    valid: u32,
    accel_mm_s2: *mut i32,
    report: *mut Report,
) -> i32 {
    if storage.is_null() || accel_mm_s2.is_null() {
        return ACC_ERR_NULL;
    }
    if !(storage as usize).is_multiple_of(mem::align_of::<State>()) {
        return ACC_ERR_STORAGE;
    }
    let state = storage.cast::<State>();
    // SAFETY: aligned, non-null, and the caller promises the storage of an init call (which the
    // magic word confirms before any other field is read).
    if unsafe { ptr::addr_of!((*state).magic).read() } != MAGIC {
        return ACC_ERR_UNINIT;
    }
    // SAFETY: initialised by `acc_controller_init` (magic set last); exclusive for this call.
    let s = unsafe { &mut *state };
    let reading = |x: f32, bit: u32| to_milli(x).filter(|_| valid & (1 << bit) != 0);
    let (rv, rl, rd) = (reading(v, 0), reading(v_lead, 1), reading(gap, 2));
    let frame = SensorFrame {
        v: rv.unwrap_or(0),
        v_lead: rl.unwrap_or(0),
        d: rd.unwrap_or(0),
        valid: [rv.is_some(), rl.is_some(), rd.is_some()],
    };
    let kernel = acc_kernels::Deployed::default();
    #[cfg(acc_builtin_model)]
    let policy = &shape::POLICY;
    #[cfg(not(acc_builtin_model))]
    let policy = &s.policy;
    let (a, rep) = controller::step_with(&kernel, policy, s.envelope.as_mut(), &mut s.guard, &mut s.window, &frame);
    // SAFETY: non-null (checked), valid for a write per the contract.
    unsafe { accel_mm_s2.write(a) };
    if !report.is_null() {
        let r = Report {
            held: rep.held,
            saturated: rep.saturated,
            implausible: rep.implausible,
            safe_action: u8::from(rep.safe_action),
            envelope: u8::from(rep.envelope),
        };
        // SAFETY: non-null, valid for a write per the contract.
        unsafe { report.write(r) };
    }
    ACC_OK
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    // No exported function has a reachable panic: with the `panic-never` feature this handler
    // calls a function that exists nowhere, and run-c.sh links the C program against that build
    // with `--gc-sections`, which succeeds only if no kept code reaches the handler.
    #[cfg(feature = "panic-never")]
    {
        unsafe extern "C" {
            // Deliberately undefined: any reachable panic becomes a link error.
            fn acc_controller_can_panic() -> !;
        }
        // SAFETY: never called when the library is panic-free, which a successful link proves.
        unsafe { acc_controller_can_panic() }
    }
    #[cfg(not(feature = "panic-never"))]
    loop {
        core::hint::spin_loop();
    }
}
