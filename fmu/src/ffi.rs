//! The exported FMI 2.0 C API. Every `unsafe` line of the crate is here.
//!
//! Each entry point:
//! 1. checks the instance pointer (NULL, and a magic word that a freed or
//!    foreign pointer does not carry);
//! 2. runs inside `catch_unwind`, so no panic crosses into C (a panic turns
//!    into `fmi2Error` and the `error` state, with a message);
//! 3. checks the state table ([`crate::state`]) before doing anything;
//! 4. checks every pointer and array argument (NULL with a non-zero length,
//!    absurd lengths) and converts C strings with explicit errors for NULL or
//!    invalid UTF-8;
//! 5. hands the work to the safe [`Instance`], then applies the status
//!    escalation rule and flushes the queued log messages through the
//!    importer's logger — always as `logger(env, name, status, category,
//!    "%s", text)`, so no text ever becomes a printf format.
//!
//! The FMU does not use the importer's allocateMemory/freeMemory
//! (`canNotUseMemoryManagementFunctions="true"`); they may be NULL.

#![allow(clippy::missing_safety_doc)]

use std::ffi::{c_char, c_int, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

use crate::instance::{Instance, Snapshot};
use crate::model_description;
use crate::state::{Func, State};
use crate::types::*;

const HANDLE_MAGIC: u64 = 0x5465_7374_4c75_6e67; // "TestLung"
const STATE_MAGIC: u64 = 0x544c_5374_6174_6531; // "TLState1"
/// Longest array an importer may pass in one call (catches negative lengths cast to size_t).
const MAX_ARRAY: usize = 1 << 24;

#[repr(C)]
struct Handle {
    magic: u64,
    callbacks: CallbackFunctions,
    name: CString,
    inst: Instance,
}

#[repr(C)]
struct StateBox {
    magic: u64,
    snap: Snapshot,
}

// ── logging ──────────────────────────────────────────────────────────────

fn c_text(s: &str) -> CString {
    CString::new(s.replace('\0', "\\0")).unwrap_or_default()
}

/// Call the importer's logger with format "%s".
fn call_logger(cb: &CallbackFunctions, name: &CStr, status: Status, category: &str, text: &str) {
    if let Some(logger) = cb.logger {
        let cat = c_text(category);
        let msg = c_text(text);
        // SAFETY: logger is the importer's fmi2CallbackLogger; every string is
        // a valid NUL-terminated C string alive for the call; the format "%s"
        // consumes exactly the one `char*` argument passed.
        unsafe {
            logger(cb.component_environment, name.as_ptr(), status, cat.as_ptr(), c"%s".as_ptr(), msg.as_ptr());
        }
    }
}

fn flush(h: &mut Handle) {
    if h.inst.has_messages() {
        for m in h.inst.take_messages() {
            call_logger(&h.callbacks, &h.name, m.status, m.category, &m.text);
        }
    }
}

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".into()
    }
}

// ── the entry wrapper ────────────────────────────────────────────────────

/// The handle behind `c`, or None for NULL / not ours / freed.
unsafe fn handle<'a>(c: Component) -> Option<&'a mut Handle> {
    if c.is_null() || !(c as usize).is_multiple_of(std::mem::align_of::<Handle>()) {
        return None;
    }
    let h = c as *mut Handle;
    // SAFETY: non-NULL and aligned; the importer passes the pointer that
    // fmi2Instantiate returned. The magic word is read first and rejects
    // pointers freed by fmi2FreeInstance.
    if unsafe { std::ptr::read_volatile(&(*h).magic) } != HANDLE_MAGIC {
        return None;
    }
    Some(unsafe { &mut *h })
}

/// Run `body` on the instance behind `c` with the state check, panic guard,
/// status escalation and log flush.
unsafe fn entry(c: Component, func: Func, body: impl FnOnce(&mut Instance) -> Status) -> Status {
    let Some(h) = (unsafe { handle(c) }) else {
        return Status::Error;
    };
    let r = catch_unwind(AssertUnwindSafe(|| {
        let inst = &mut h.inst;
        if !func.allowed_in(inst.state) {
            return inst.error(format!("{}: not allowed in state `{}`", func.name(), inst.state.name()));
        }
        if inst.log.calls() {
            inst.log(Status::Ok, "logCalls", func.name().to_string());
        }
        let s = body(inst);
        inst.state = inst.state.after(s);
        s
    }));
    let status = match r {
        Ok(s) => s,
        Err(p) => {
            let text = panic_text(p.as_ref());
            h.inst.state = State::Error;
            h.inst.error(format!("{}: internal error (panic): {text}", func.name()))
        }
    };
    flush(h);
    status
}

/// `n` elements at `p` as a slice; NULL is allowed only for `n == 0`.
unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T], String> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(format!("{what} is NULL but its length is {n}"));
    }
    if n > MAX_ARRAY {
        return Err(format!("{what} has an implausible length {n}"));
    }
    // SAFETY: non-NULL, and the importer promises `n` elements (FMI 2.0 §2.1).
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> Result<&'a mut [T], String> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(format!("{what} is NULL but its length is {n}"));
    }
    if n > MAX_ARRAY {
        return Err(format!("{what} has an implausible length {n}"));
    }
    // SAFETY: as in `slice`; the importer owns the writable array.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// A C string argument as UTF-8.
unsafe fn c_str<'a>(p: FmiString, what: &str) -> Result<&'a str, String> {
    if p.is_null() {
        return Err(format!("{what} is NULL"));
    }
    // SAFETY: non-NULL, NUL-terminated by the FMI contract.
    unsafe { CStr::from_ptr(p) }.to_str().map_err(|_| format!("{what} is not valid UTF-8"))
}

macro_rules! try_arg {
    ($inst:expr, $func:literal, $e:expr) => {
        match $e {
            Ok(v) => v,
            Err(e) => return $inst.error(format!(concat!($func, ": {}"), e)),
        }
    };
}

// ── inquiry ──────────────────────────────────────────────────────────────

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    TYPES_PLATFORM.as_ptr() as *const c_char
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    VERSION.as_ptr() as *const c_char
}

// ── creation and destruction ─────────────────────────────────────────────

/// `file:///a/b%20c/` → `/a/b c/`.
fn file_uri_to_path(uri: &str) -> Option<PathBuf> {
    let rest = uri.strip_prefix("file://").or_else(|| uri.strip_prefix("file:"))?;
    let rest = rest.strip_prefix("localhost").unwrap_or(rest);
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = std::str::from_utf8(bytes.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    Some(PathBuf::from(String::from_utf8(out).ok()?))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: FmiString,
    fmu_type: c_int,
    fmu_guid: FmiString,
    fmu_resource_location: FmiString,
    functions: *const CallbackFunctions,
    _visible: Boolean,
    logging_on: Boolean,
) -> Component {
    let r = catch_unwind(AssertUnwindSafe(|| -> Component {
        if functions.is_null() {
            eprintln!("TestLung: fmi2Instantiate: the callback functions pointer is NULL; no instance created");
            return std::ptr::null_mut();
        }
        // SAFETY: non-NULL; the importer passes a valid fmi2CallbackFunctions.
        let cb: CallbackFunctions = unsafe { *functions };
        if cb.logger.is_none() {
            eprintln!("TestLung: fmi2Instantiate: functions->logger is NULL; no instance created");
            return std::ptr::null_mut();
        }
        let name = match unsafe { c_str(instance_name, "instanceName") } {
            Ok(n) if !n.is_empty() => n.to_string(),
            Ok(_) => {
                call_logger(&cb, c"", Status::Error, "logStatusError", "fmi2Instantiate: instanceName is empty");
                return std::ptr::null_mut();
            }
            Err(e) => {
                call_logger(&cb, c"", Status::Error, "logStatusError", &format!("fmi2Instantiate: {e}"));
                return std::ptr::null_mut();
            }
        };
        let cname = c_text(&name);
        let fail = |text: String| -> Component {
            call_logger(&cb, &cname, Status::Error, "logStatusError", &format!("fmi2Instantiate: {text}"));
            std::ptr::null_mut()
        };
        match FmiType::from_raw(fmu_type) {
            Some(FmiType::CoSimulation) => {}
            Some(FmiType::ModelExchange) => {
                return fail("fmuType fmi2ModelExchange requested, but TestLung is a Co-Simulation FMU only".into())
            }
            None => return fail(format!("fmuType {fmu_type} is not an fmi2Type")),
        }
        let guid = match unsafe { c_str(fmu_guid, "fmuGUID") } {
            Ok(g) => g,
            Err(e) => return fail(e),
        };
        if guid != model_description::guid() {
            return fail(format!(
                "fmuGUID {guid} does not match this binary's GUID {} (modelDescription.xml and binary differ)",
                model_description::guid()
            ));
        }
        let resources = if fmu_resource_location.is_null() {
            None
        } else {
            match unsafe { c_str(fmu_resource_location, "fmuResourceLocation") } {
                Ok(u) => file_uri_to_path(u),
                Err(_) => None,
            }
        };
        let inst = Instance::new(&name, logging_on != FMI2_FALSE, resources);
        let h = Box::new(Handle { magic: HANDLE_MAGIC, callbacks: cb, name: cname, inst });
        Box::into_raw(h) as Component
    }));
    r.unwrap_or(std::ptr::null_mut())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: Component) {
    let Some(h) = (unsafe { handle(c) }) else {
        return;
    };
    if !Func::FreeInstance.allowed_in(h.inst.state) {
        let text = format!("fmi2FreeInstance: not allowed in state `{}`", h.inst.state.name());
        h.inst.error(text);
        flush(h);
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        h.magic = 0;
        // SAFETY: `c` came from Box::into_raw in fmi2Instantiate and the magic
        // word (now cleared) shows it has not been freed before.
        drop(unsafe { Box::from_raw(c as *mut Handle) });
    }));
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(c: Component, logging_on: Boolean, n: usize, categories: *const FmiString) -> Status {
    unsafe {
        entry(c, Func::SetDebugLogging, |inst| {
            let ptrs = try_arg!(inst, "fmi2SetDebugLogging", slice(categories, n, "categories"));
            let mut cats = Vec::with_capacity(n);
            for (i, &p) in ptrs.iter().enumerate() {
                cats.push(try_arg!(inst, "fmi2SetDebugLogging", c_str(p, &format!("categories[{i}]"))).to_string());
            }
            inst.set_debug_logging(logging_on != FMI2_FALSE, &cats)
        })
    }
}

// ── initialization, termination, reset ───────────────────────────────────

#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: Component,
    _tolerance_defined: Boolean,
    _tolerance: Real,
    start_time: Real,
    stop_time_defined: Boolean,
    stop_time: Real,
) -> Status {
    unsafe {
        entry(c, Func::SetupExperiment, |inst| {
            inst.setup_experiment(start_time, if stop_time_defined != FMI2_FALSE { Some(stop_time) } else { None })
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Component) -> Status {
    unsafe { entry(c, Func::EnterInitializationMode, |inst| inst.enter_initialization_mode()) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Component) -> Status {
    unsafe { entry(c, Func::ExitInitializationMode, |inst| inst.exit_initialization_mode()) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: Component) -> Status {
    unsafe { entry(c, Func::Terminate, |inst| inst.terminate()) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: Component) -> Status {
    unsafe { entry(c, Func::Reset, |inst| inst.reset()) }
}

// ── getting and setting variables ────────────────────────────────────────

#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(c: Component, vr: *const ValueReference, nvr: usize, value: *mut Real) -> Status {
    unsafe {
        entry(c, Func::GetReal, |inst| {
            let vr = try_arg!(inst, "fmi2GetReal", slice(vr, nvr, "vr"));
            let out = try_arg!(inst, "fmi2GetReal", slice_mut(value, nvr, "value"));
            inst.get_real(vr, out)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(c: Component, vr: *const ValueReference, nvr: usize, value: *mut Integer) -> Status {
    unsafe {
        entry(c, Func::GetInteger, |inst| {
            let vr = try_arg!(inst, "fmi2GetInteger", slice(vr, nvr, "vr"));
            let out = try_arg!(inst, "fmi2GetInteger", slice_mut(value, nvr, "value"));
            inst.get_integer(vr, out)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(c: Component, vr: *const ValueReference, nvr: usize, value: *mut Boolean) -> Status {
    unsafe {
        entry(c, Func::GetBoolean, |inst| {
            let vr = try_arg!(inst, "fmi2GetBoolean", slice(vr, nvr, "vr"));
            let out = try_arg!(inst, "fmi2GetBoolean", slice_mut(value, nvr, "value"));
            let mut b = vec![false; nvr];
            let s = inst.get_boolean(vr, &mut b);
            for (o, x) in out.iter_mut().zip(b) {
                *o = if x { FMI2_TRUE } else { FMI2_FALSE };
            }
            s
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(c: Component, vr: *const ValueReference, nvr: usize, value: *mut FmiString) -> Status {
    unsafe {
        entry(c, Func::GetString, |inst| {
            let vr = try_arg!(inst, "fmi2GetString", slice(vr, nvr, "vr"));
            let out = try_arg!(inst, "fmi2GetString", slice_mut(value, nvr, "value"));
            let s = inst.get_string(vr);
            if s == Status::Ok {
                for (o, cs) in out.iter_mut().zip(&inst.strings) {
                    *o = cs.as_ptr();
                }
            }
            s
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(c: Component, vr: *const ValueReference, nvr: usize, value: *const Real) -> Status {
    unsafe {
        entry(c, Func::SetReal, |inst| {
            let vr = try_arg!(inst, "fmi2SetReal", slice(vr, nvr, "vr"));
            let v = try_arg!(inst, "fmi2SetReal", slice(value, nvr, "value"));
            inst.set_real(vr, v)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(c: Component, vr: *const ValueReference, nvr: usize, value: *const Integer) -> Status {
    unsafe {
        entry(c, Func::SetInteger, |inst| {
            let vr = try_arg!(inst, "fmi2SetInteger", slice(vr, nvr, "vr"));
            let v = try_arg!(inst, "fmi2SetInteger", slice(value, nvr, "value"));
            inst.set_integer(vr, v)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(c: Component, vr: *const ValueReference, nvr: usize, value: *const Boolean) -> Status {
    unsafe {
        entry(c, Func::SetBoolean, |inst| {
            let vr = try_arg!(inst, "fmi2SetBoolean", slice(vr, nvr, "vr"));
            let v = try_arg!(inst, "fmi2SetBoolean", slice(value, nvr, "value"));
            let b: Vec<bool> = v.iter().map(|&x| x != FMI2_FALSE).collect();
            inst.set_boolean(vr, &b)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(c: Component, vr: *const ValueReference, nvr: usize, value: *const FmiString) -> Status {
    unsafe {
        entry(c, Func::SetString, |inst| {
            let vr = try_arg!(inst, "fmi2SetString", slice(vr, nvr, "vr"));
            let ptrs = try_arg!(inst, "fmi2SetString", slice(value, nvr, "value"));
            let mut vals = Vec::with_capacity(nvr);
            for (i, &p) in ptrs.iter().enumerate() {
                vals.push(try_arg!(inst, "fmi2SetString", c_str(p, &format!("value[{i}]"))).to_string());
            }
            inst.set_string(vr, &vals)
        })
    }
}

// ── FMU state ────────────────────────────────────────────────────────────

/// The snapshot behind an FMU-state pointer, if it is one of ours.
unsafe fn state_box<'a>(s: FmuState) -> Option<&'a mut StateBox> {
    if s.is_null() || !(s as usize).is_multiple_of(std::mem::align_of::<StateBox>()) {
        return None;
    }
    let b = s as *mut StateBox;
    // SAFETY: non-NULL and aligned; created by Box::into_raw below; the magic
    // word rejects freed and foreign pointers.
    if unsafe { std::ptr::read_volatile(&(*b).magic) } != STATE_MAGIC {
        return None;
    }
    Some(unsafe { &mut *b })
}

/// Store `snap` in `*slot`, reusing the state already there (FMI 2.0 §2.1.8).
unsafe fn store_state(slot: *mut FmuState, snap: Snapshot) -> Result<(), String> {
    // SAFETY: slot checked non-NULL by the callers.
    let cur = unsafe { *slot };
    if cur.is_null() {
        let b = Box::new(StateBox { magic: STATE_MAGIC, snap });
        unsafe { *slot = Box::into_raw(b) as FmuState };
        Ok(())
    } else {
        match unsafe { state_box(cur) } {
            Some(b) => {
                b.snap = snap;
                Ok(())
            }
            None => Err("*FMUstate is neither NULL nor an FMU state of TestLung".into()),
        }
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: Component, state: *mut FmuState) -> Status {
    unsafe {
        entry(c, Func::GetFmuState, |inst| {
            if state.is_null() {
                return inst.error("fmi2GetFMUstate: FMUstate is NULL".into());
            }
            let snap = match inst.snapshot() {
                Ok(s) => s,
                Err(st) => return st,
            };
            try_arg!(inst, "fmi2GetFMUstate", store_state(state, snap));
            Status::Ok
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: Component, state: FmuState) -> Status {
    unsafe {
        entry(c, Func::SetFmuState, |inst| match state_box(state) {
            Some(b) => inst.restore(&b.snap),
            None => inst.error("fmi2SetFMUstate: FMUstate is NULL or not an FMU state of TestLung".into()),
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: Component, state: *mut FmuState) -> Status {
    unsafe {
        entry(c, Func::FreeFmuState, |inst| {
            if state.is_null() {
                return inst.error("fmi2FreeFMUstate: FMUstate is NULL".into());
            }
            let cur = *state;
            if cur.is_null() {
                return Status::Ok;
            }
            match state_box(cur) {
                Some(b) => {
                    b.magic = 0;
                    // SAFETY: created by Box::into_raw in store_state, not yet freed (magic).
                    drop(Box::from_raw(cur as *mut StateBox));
                    *state = std::ptr::null_mut();
                    Status::Ok
                }
                None => inst.error("fmi2FreeFMUstate: *FMUstate is not an FMU state of TestLung".into()),
            }
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(c: Component, state: FmuState, size: *mut usize) -> Status {
    unsafe {
        entry(c, Func::SerializedFmuStateSize, |inst| {
            if size.is_null() {
                return inst.error("fmi2SerializedFMUstateSize: size is NULL".into());
            }
            let Some(b) = state_box(state) else {
                return inst.error("fmi2SerializedFMUstateSize: FMUstate is NULL or not an FMU state of TestLung".into());
            };
            let bytes = try_arg!(inst, "fmi2SerializedFMUstateSize", Instance::serialize(&b.snap));
            *size = bytes.len();
            Status::Ok
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(c: Component, state: FmuState, out: *mut Byte, size: usize) -> Status {
    unsafe {
        entry(c, Func::SerializeFmuState, |inst| {
            let Some(b) = state_box(state) else {
                return inst.error("fmi2SerializeFMUstate: FMUstate is NULL or not an FMU state of TestLung".into());
            };
            let bytes = try_arg!(inst, "fmi2SerializeFMUstate", Instance::serialize(&b.snap));
            if size < bytes.len() {
                return inst.error(format!(
                    "fmi2SerializeFMUstate: buffer of {size} bytes is smaller than the {} bytes fmi2SerializedFMUstateSize reported",
                    bytes.len()
                ));
            }
            let dst = try_arg!(inst, "fmi2SerializeFMUstate", slice_mut(out as *mut u8, bytes.len(), "serializedState"));
            dst.copy_from_slice(&bytes);
            Status::Ok
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(c: Component, data: *const Byte, size: usize, state: *mut FmuState) -> Status {
    unsafe {
        entry(c, Func::DeSerializeFmuState, |inst| {
            if state.is_null() {
                return inst.error("fmi2DeSerializeFMUstate: FMUstate is NULL".into());
            }
            if data.is_null() {
                return inst.error("fmi2DeSerializeFMUstate: serializedState is NULL".into());
            }
            let bytes = try_arg!(inst, "fmi2DeSerializeFMUstate", slice(data as *const u8, size, "serializedState"));
            let snap = try_arg!(inst, "fmi2DeSerializeFMUstate", Instance::deserialize(bytes));
            try_arg!(inst, "fmi2DeSerializeFMUstate", store_state(state, snap));
            Status::Ok
        })
    }
}

// ── derivatives (not provided) ───────────────────────────────────────────

#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: Component,
    _v_unknown: *const ValueReference,
    _n_unknown: usize,
    _v_known: *const ValueReference,
    _n_known: usize,
    _dv_known: *const Real,
    _dv_unknown: *mut Real,
) -> Status {
    unsafe {
        entry(c, Func::GetDirectionalDerivative, |inst| {
            inst.error("fmi2GetDirectionalDerivative: not provided (providesDirectionalDerivative = false)".into())
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: Component,
    _vr: *const ValueReference,
    _nvr: usize,
    _order: *const Integer,
    _value: *const Real,
) -> Status {
    unsafe {
        entry(c, Func::SetRealInputDerivatives, |inst| {
            inst.error("fmi2SetRealInputDerivatives: inputs are not interpolated (canInterpolateInputs = false)".into())
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: Component,
    _vr: *const ValueReference,
    _nvr: usize,
    _order: *const Integer,
    _value: *mut Real,
) -> Status {
    unsafe {
        entry(c, Func::GetRealOutputDerivatives, |inst| {
            inst.error("fmi2GetRealOutputDerivatives: not provided (maxOutputDerivativeOrder = 0)".into())
        })
    }
}

// ── stepping ─────────────────────────────────────────────────────────────

#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(c: Component, t: Real, h: Real, _no_set_prior: Boolean) -> Status {
    unsafe { entry(c, Func::DoStep, |inst| inst.do_step(t, h)) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: Component) -> Status {
    // DoStep is synchronous: the state table never allows this (no step in progress).
    unsafe { entry(c, Func::CancelStep, |inst| inst.error("fmi2CancelStep: no asynchronous step in progress".into())) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(c: Component, kind: c_int, value: *mut Status) -> Status {
    unsafe {
        entry(c, Func::GetStatus, |inst| {
            if value.is_null() {
                return inst.error("fmi2GetStatus: value is NULL".into());
            }
            match StatusKind::from_raw(kind) {
                Some(StatusKind::DoStepStatus) => {
                    *value = inst.last_step_status();
                    Status::Ok
                }
                Some(_) => Status::Discard,
                None => inst.error(format!("fmi2GetStatus: {kind} is not an fmi2StatusKind")),
            }
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(c: Component, kind: c_int, value: *mut Real) -> Status {
    unsafe {
        entry(c, Func::GetRealStatus, |inst| {
            if value.is_null() {
                return inst.error("fmi2GetRealStatus: value is NULL".into());
            }
            match StatusKind::from_raw(kind) {
                Some(StatusKind::LastSuccessfulTime) => {
                    *value = inst.time();
                    Status::Ok
                }
                Some(_) => Status::Discard,
                None => inst.error(format!("fmi2GetRealStatus: {kind} is not an fmi2StatusKind")),
            }
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(c: Component, kind: c_int, value: *mut Integer) -> Status {
    unsafe {
        entry(c, Func::GetIntegerStatus, |inst| {
            if value.is_null() {
                return inst.error("fmi2GetIntegerStatus: value is NULL".into());
            }
            match StatusKind::from_raw(kind) {
                Some(_) => Status::Discard, // no Integer status is defined for this FMU
                None => inst.error(format!("fmi2GetIntegerStatus: {kind} is not an fmi2StatusKind")),
            }
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(c: Component, kind: c_int, value: *mut Boolean) -> Status {
    unsafe {
        entry(c, Func::GetBooleanStatus, |inst| {
            if value.is_null() {
                return inst.error("fmi2GetBooleanStatus: value is NULL".into());
            }
            match StatusKind::from_raw(kind) {
                Some(StatusKind::Terminated) => {
                    *value = FMI2_FALSE; // the FMU never asks to end the simulation
                    Status::Ok
                }
                Some(_) => Status::Discard,
                None => inst.error(format!("fmi2GetBooleanStatus: {kind} is not an fmi2StatusKind")),
            }
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(c: Component, kind: c_int, value: *mut FmiString) -> Status {
    unsafe {
        entry(c, Func::GetStringStatus, |inst| {
            if value.is_null() {
                return inst.error("fmi2GetStringStatus: value is NULL".into());
            }
            match StatusKind::from_raw(kind) {
                Some(_) => Status::Discard, // no asynchronous step, so no pending-status text
                None => inst.error(format!("fmi2GetStringStatus: {kind} is not an fmi2StatusKind")),
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resource_uri_is_decoded() {
        assert_eq!(file_uri_to_path("file:///tmp/a%20b/resources/"), Some(PathBuf::from("/tmp/a b/resources/")));
        assert_eq!(file_uri_to_path("file:/tmp/x"), Some(PathBuf::from("/tmp/x")));
        assert_eq!(file_uri_to_path("http://x"), None);
        assert_eq!(file_uri_to_path("file:///bad%2"), None);
    }
}
