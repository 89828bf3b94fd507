//! The bodies of the exported FMI 2.0 C API, generic over the [`Model`];
//! [`export_fmi2!`](crate::export_fmi2) emits the `#[no_mangle]` symbols
//! that call them. Every `unsafe` operation of the layer is here, each in
//! its own block with its own `SAFETY` note.
//!
//! Each entry point:
//! 1. looks the instance pointer up in the model's registry of live
//!    instances ([`super::registry`]) *before* touching it: NULL, foreign
//!    and freed pointers give `fmi2Error` (`fmi2FreeInstance` ignores them)
//!    and are never read;
//! 2. runs inside `catch_unwind`, so no panic crosses into C (a panic turns
//!    into `fmi2Error` and the `error` state, with a message);
//! 3. checks the state table ([`super::state`]) before doing anything;
//! 4. checks every pointer and array argument (NULL with a non-zero length,
//!    absurd lengths) and converts C strings with explicit errors for NULL or
//!    invalid UTF-8;
//! 5. hands the work to the safe [`Instance`], then applies the status
//!    escalation rule and flushes the queued log messages through the
//!    importer's logger — always as `logger(env, name, status, category,
//!    "%s", text)`, so no text ever becomes a printf format.
//!
//! FMU states are handled the same way (their own registry per model).
//! The FMU does not use the importer's allocateMemory/freeMemory
//! (`canNotUseMemoryManagementFunctions="true"`); they may be NULL.
//!
//! # Safety (all functions)
//! The caller is an FMI 2.0 importer: every non-NULL pointer argument
//! points to as many valid elements as the accompanying length says, every
//! non-NULL string is NUL-terminated, output pointers are writable, and one
//! instance is not used from two threads at once (FMI 2.0.4 §2.1). Instance
//! and FMU-state pointers need *not* be valid: they are checked against the
//! registries first.

use std::ffi::{c_char, c_int, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

use super::description;
use super::error::CallError;
use super::instance::{Instance, Snapshot};
use super::model::Model;
use super::state::{Func, State};
use super::types::*;

/// Longest array an importer may pass in one call (catches negative lengths cast to size_t).
const MAX_ARRAY: usize = 1 << 24;

/// What `fmi2Instantiate` hands out (as the `fmi2Component`).
struct Handle<M: Model> {
    callbacks: CallbackFunctions,
    name: CString,
    inst: Instance<M>,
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
        // SAFETY: `logger` is the importer's fmi2CallbackLogger; every string
        // is a valid NUL-terminated C string alive for the call; the format
        // "%s" consumes exactly the one `char*` argument passed.
        unsafe { logger(cb.component_environment, name.as_ptr(), status, cat.as_ptr(), c"%s".as_ptr(), msg.as_ptr()) };
    }
}

#[inline]
fn flush<M: Model>(h: &mut Handle<M>) {
    if h.inst.has_messages() {
        flush_slow(h);
    }
}

#[cold]
#[inline(never)]
fn flush_slow<M: Model>(h: &mut Handle<M>) {
    for m in h.inst.take_messages() {
        call_logger(&h.callbacks, &h.name, m.status, m.category, &m.text);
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

// ── handles ──────────────────────────────────────────────────────────────

/// The handle behind `c` if `c` is a live instance of `M`; None otherwise
/// (NULL, foreign, freed), decided without dereferencing `c`.
#[inline]
fn handle<'a, M: Model>(c: Component) -> Option<&'a mut Handle<M>> {
    if !M::interface().instances.contains(c as usize) {
        return None;
    }
    // SAFETY: `c` is in the registry of live instances of `M`: it came from
    // Box::into_raw(Box<Handle<M>>) in `instantiate::<M>` and `free_instance`
    // has not removed (and dropped) it yet. The importer does not use one
    // instance from two threads at once, so this is the only reference.
    Some(unsafe { &mut *(c as *mut Handle<M>) })
}

/// The snapshot behind an FMU-state pointer if it is a live state of `M`
/// (decided without dereferencing it).
fn state_box<'a, M: Model>(s: FmuState) -> Option<&'a mut Snapshot<M>> {
    if !M::interface().states.contains(s as usize) {
        return None;
    }
    // SAFETY: `s` is in the registry of live FMU states of `M`: it came from
    // Box::into_raw(Box<Snapshot<M>>) in `store_state` and `free_fmu_state`
    // has not removed it; an FMU state belongs to the instance that is
    // making this call.
    Some(unsafe { &mut *(s as *mut Snapshot<M>) })
}

/// Run `body` on the instance behind `c` with the state check, panic guard,
/// status escalation and log flush.
#[inline]
fn entry<M: Model>(c: Component, func: Func, body: impl FnOnce(&mut Instance<M>) -> Status) -> Status {
    let Some(h) = handle::<M>(c) else {
        return Status::Error;
    };
    let r = catch_unwind(AssertUnwindSafe(|| {
        let inst = &mut h.inst;
        if !func.allowed_in(inst.state) {
            return inst.error(format!("{}: not allowed in state `{}`", func.name(), inst.state.name()));
        }
        if inst.log.flags.calls() {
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

// ── arguments ────────────────────────────────────────────────────────────

/// Why a pointer argument cannot be used.
#[derive(Debug, thiserror::Error)]
enum ArgError {
    #[error("{0} is NULL but its length is {1}")]
    NullArray(String, usize),
    #[error("{0} has an implausible length {1}")]
    Length(String, usize),
    #[error("{0} is NULL")]
    Null(String),
    #[error("{0} is not valid UTF-8")]
    Utf8(String),
}

#[inline]
fn check_array<T>(p: *const T, n: usize, what: &str) -> Result<bool, ArgError> {
    if n == 0 {
        return Ok(false);
    }
    if p.is_null() {
        return Err(ArgError::NullArray(what.into(), n));
    }
    if n > MAX_ARRAY {
        return Err(ArgError::Length(what.into(), n));
    }
    Ok(true)
}

/// `n` elements at `p` as a slice; NULL is allowed only for `n == 0`.
///
/// # Safety
/// A non-NULL `p` points to `n` initialized elements that stay valid and
/// unaliased by writes for `'a` (the importer's array for this call).
#[inline]
unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T], ArgError> {
    if !check_array(p, n, what)? {
        return Ok(&[]);
    }
    // SAFETY: non-NULL and of plausible length (checked above); the caller
    // guarantees `n` valid elements for `'a`.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// As [`slice`], writable.
///
/// # Safety
/// A non-NULL `p` points to `n` writable elements, not otherwise accessed during `'a`.
#[inline]
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> Result<&'a mut [T], ArgError> {
    if !check_array(p, n, what)? {
        return Ok(&mut []);
    }
    // SAFETY: non-NULL and of plausible length (checked above); the caller
    // guarantees `n` writable elements that nothing else accesses for `'a`.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// A C string argument as UTF-8.
///
/// # Safety
/// A non-NULL `p` points to a NUL-terminated string valid for `'a`.
unsafe fn c_str<'a>(p: FmiString, what: &str) -> Result<&'a str, ArgError> {
    if p.is_null() {
        return Err(ArgError::Null(what.into()));
    }
    // SAFETY: non-NULL; NUL-terminated and valid for `'a` by the caller's contract.
    let s = unsafe { CStr::from_ptr(p) };
    s.to_str().map_err(|_| ArgError::Utf8(what.into()))
}

/// C strings at `ptrs` as owned UTF-8.
///
/// # Safety
/// Every non-NULL element of `ptrs` is a NUL-terminated string.
unsafe fn c_strings(ptrs: &[FmiString], what: &str) -> Result<Vec<String>, ArgError> {
    let mut out = Vec::with_capacity(ptrs.len());
    for (i, &p) in ptrs.iter().enumerate() {
        // SAFETY: an element of the importer's string array (caller's contract).
        out.push(unsafe { c_str(p, &format!("{what}[{i}]")) }?.to_string());
    }
    Ok(out)
}

/// Write `v` to the importer's out-pointer `p` (NULL → error).
///
/// # Safety
/// A non-NULL `p` is writable for one `T`.
unsafe fn write_out<T>(p: *mut T, v: T, what: &str) -> Result<(), ArgError> {
    if p.is_null() {
        return Err(ArgError::Null(what.into()));
    }
    // SAFETY: non-NULL; writable for one T by the caller's contract.
    unsafe { p.write(v) };
    Ok(())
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

pub fn get_types_platform() -> *const c_char {
    TYPES_PLATFORM.as_ptr() as *const c_char
}

pub fn get_version() -> *const c_char {
    VERSION.as_ptr() as *const c_char
}

// ── creation and destruction ─────────────────────────────────────────────

/// `file:///a/b%20c/` → `/a/b c/`.
pub fn file_uri_to_path(uri: &str) -> Option<PathBuf> {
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

/// fmi2Instantiate.
///
/// # Safety
/// See the module doc; `functions` is NULL or points to an fmi2CallbackFunctions.
pub unsafe fn instantiate<M: Model>(
    instance_name: FmiString,
    fmu_type: c_int,
    fmu_guid: FmiString,
    fmu_resource_location: FmiString,
    functions: *const CallbackFunctions,
    _visible: Boolean,
    logging_on: Boolean,
) -> Component {
    let id = M::IDENTIFIER;
    let r = catch_unwind(AssertUnwindSafe(|| -> Component {
        if functions.is_null() {
            eprintln!("{id}: fmi2Instantiate: the callback functions pointer is NULL; no instance created");
            return std::ptr::null_mut();
        }
        // SAFETY: non-NULL; the importer passes a valid fmi2CallbackFunctions
        // (copied out, so nothing refers to the importer's struct afterwards).
        let cb: CallbackFunctions = unsafe { functions.read() };
        if cb.logger.is_none() {
            eprintln!("{id}: fmi2Instantiate: functions->logger is NULL; no instance created");
            return std::ptr::null_mut();
        }
        // SAFETY: a string argument of the importer (module contract).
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
                return fail(format!("fmuType fmi2ModelExchange requested, but {id} is a Co-Simulation FMU only"))
            }
            None => return fail(format!("fmuType {fmu_type} is not an fmi2Type")),
        }
        // SAFETY: a string argument of the importer (module contract).
        let guid = match unsafe { c_str(fmu_guid, "fmuGUID") } {
            Ok(g) => g,
            Err(e) => return fail(e.to_string()),
        };
        let own = description::guid::<M>();
        if guid != own {
            return fail(format!("fmuGUID {guid} does not match this binary's GUID {own} (modelDescription.xml and binary differ)"));
        }
        // SAFETY: a string argument of the importer (module contract); NULL is allowed.
        // NULL or "" = no resources; anything else must be a readable file URI
        let resources = match unsafe { c_str(fmu_resource_location, "fmuResourceLocation") } {
            Ok("") | Err(ArgError::Null(_)) => None,
            Err(e) => return fail(e.to_string()),
            Ok(u) => match file_uri_to_path(u) {
                Some(p) => Some(p),
                None => return fail(CallError::ResourceUri(u.to_string()).to_string()),
            },
        };
        let inst = match Instance::<M>::new(&name, logging_on != FMI2_FALSE, resources) {
            Ok(i) => i,
            Err(e) => return fail(e.to_string()),
        };
        let c = Box::into_raw(Box::new(Handle { callbacks: cb, name: cname, inst })) as Component;
        M::interface().instances.insert(c as usize);
        c
    }));
    r.unwrap_or(std::ptr::null_mut())
}

/// fmi2FreeInstance: a pointer that is not a live instance is ignored.
pub fn free_instance<M: Model>(c: Component) {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        let Some(h) = handle::<M>(c) else {
            return;
        };
        if !Func::FreeInstance.allowed_in(h.inst.state) {
            let text = format!("fmi2FreeInstance: not allowed in state `{}`", h.inst.state.name());
            h.inst.error(text);
            flush(h);
            return;
        }
        if M::interface().instances.remove(c as usize) {
            // SAFETY: `c` was live (just removed from the registry, so no later
            // call can reach it) and came from Box::into_raw(Box<Handle<M>>).
            drop(unsafe { Box::from_raw(c as *mut Handle<M>) });
        }
    }));
}

/// fmi2SetDebugLogging.
///
/// # Safety
/// See the module doc.
pub unsafe fn set_debug_logging<M: Model>(c: Component, logging_on: Boolean, n: usize, categories: *const FmiString) -> Status {
    entry::<M>(c, Func::SetDebugLogging, |inst| {
        // SAFETY: the importer's array of `n` strings (module contract).
        let ptrs = try_arg!(inst, "fmi2SetDebugLogging", unsafe { slice(categories, n, "categories") });
        // SAFETY: its elements are NULL or NUL-terminated strings (module contract).
        let cats = try_arg!(inst, "fmi2SetDebugLogging", unsafe { c_strings(ptrs, "categories") });
        inst.set_debug_logging(logging_on != FMI2_FALSE, &cats)
    })
}

// ── initialization, termination, reset ───────────────────────────────────

pub fn setup_experiment<M: Model>(c: Component, start_time: Real, stop_time_defined: Boolean, stop_time: Real) -> Status {
    entry::<M>(c, Func::SetupExperiment, |inst| {
        inst.setup_experiment(start_time, if stop_time_defined != FMI2_FALSE { Some(stop_time) } else { None })
    })
}

pub fn enter_initialization_mode<M: Model>(c: Component) -> Status {
    entry::<M>(c, Func::EnterInitializationMode, |inst| inst.enter_initialization_mode())
}

pub fn exit_initialization_mode<M: Model>(c: Component) -> Status {
    entry::<M>(c, Func::ExitInitializationMode, |inst| inst.exit_initialization_mode())
}

pub fn terminate<M: Model>(c: Component) -> Status {
    entry::<M>(c, Func::Terminate, |inst| inst.terminate())
}

pub fn reset<M: Model>(c: Component) -> Status {
    entry::<M>(c, Func::Reset, |inst| inst.reset())
}

// ── getting and setting variables ────────────────────────────────────────

/// fmi2GetReal.
///
/// # Safety
/// See the module doc.
#[inline]
pub unsafe fn get_real<M: Model>(c: Component, vr: *const ValueReference, nvr: usize, value: *mut Real) -> Status {
    entry::<M>(c, Func::GetReal, |inst| {
        // SAFETY: the importer's array of `nvr` value references (module contract).
        let vr = try_arg!(inst, "fmi2GetReal", unsafe { slice(vr, nvr, "vr") });
        // SAFETY: the importer's writable array of `nvr` values (module contract).
        let out = try_arg!(inst, "fmi2GetReal", unsafe { slice_mut(value, nvr, "value") });
        inst.get::<f64>(vr, out)
    })
}

/// fmi2GetInteger.
///
/// # Safety
/// See the module doc.
pub unsafe fn get_integer<M: Model>(c: Component, vr: *const ValueReference, nvr: usize, value: *mut Integer) -> Status {
    entry::<M>(c, Func::GetInteger, |inst| {
        // SAFETY: the importer's array of `nvr` value references (module contract).
        let vr = try_arg!(inst, "fmi2GetInteger", unsafe { slice(vr, nvr, "vr") });
        // SAFETY: the importer's writable array of `nvr` values (module contract).
        let out = try_arg!(inst, "fmi2GetInteger", unsafe { slice_mut(value, nvr, "value") });
        inst.get::<i32>(vr, out)
    })
}

/// fmi2GetBoolean.
///
/// # Safety
/// See the module doc.
pub unsafe fn get_boolean<M: Model>(c: Component, vr: *const ValueReference, nvr: usize, value: *mut Boolean) -> Status {
    entry::<M>(c, Func::GetBoolean, |inst| {
        // SAFETY: the importer's array of `nvr` value references (module contract).
        let vr = try_arg!(inst, "fmi2GetBoolean", unsafe { slice(vr, nvr, "vr") });
        // SAFETY: the importer's writable array of `nvr` values (module contract).
        let out = try_arg!(inst, "fmi2GetBoolean", unsafe { slice_mut(value, nvr, "value") });
        let mut b = vec![false; nvr];
        let s = inst.get::<bool>(vr, &mut b);
        for (o, x) in out.iter_mut().zip(b) {
            *o = if x { FMI2_TRUE } else { FMI2_FALSE };
        }
        s
    })
}

/// fmi2GetString (the strings stay valid until the next call on the instance).
///
/// # Safety
/// See the module doc.
pub unsafe fn get_string<M: Model>(c: Component, vr: *const ValueReference, nvr: usize, value: *mut FmiString) -> Status {
    entry::<M>(c, Func::GetString, |inst| {
        // SAFETY: the importer's array of `nvr` value references (module contract).
        let vr = try_arg!(inst, "fmi2GetString", unsafe { slice(vr, nvr, "vr") });
        // SAFETY: the importer's writable array of `nvr` string pointers (module contract).
        let out = try_arg!(inst, "fmi2GetString", unsafe { slice_mut(value, nvr, "value") });
        let s = inst.get_strings(vr);
        if s == Status::Ok {
            for (o, cs) in out.iter_mut().zip(&inst.strings) {
                *o = cs.as_ptr();
            }
        }
        s
    })
}

/// fmi2SetReal.
///
/// # Safety
/// See the module doc.
#[inline]
pub unsafe fn set_real<M: Model>(c: Component, vr: *const ValueReference, nvr: usize, value: *const Real) -> Status {
    entry::<M>(c, Func::SetReal, |inst| {
        // SAFETY: the importer's array of `nvr` value references (module contract).
        let vr = try_arg!(inst, "fmi2SetReal", unsafe { slice(vr, nvr, "vr") });
        // SAFETY: the importer's array of `nvr` values (module contract).
        let v = try_arg!(inst, "fmi2SetReal", unsafe { slice(value, nvr, "value") });
        inst.set::<f64>(vr, v)
    })
}

/// fmi2SetInteger.
///
/// # Safety
/// See the module doc.
pub unsafe fn set_integer<M: Model>(c: Component, vr: *const ValueReference, nvr: usize, value: *const Integer) -> Status {
    entry::<M>(c, Func::SetInteger, |inst| {
        // SAFETY: the importer's array of `nvr` value references (module contract).
        let vr = try_arg!(inst, "fmi2SetInteger", unsafe { slice(vr, nvr, "vr") });
        // SAFETY: the importer's array of `nvr` values (module contract).
        let v = try_arg!(inst, "fmi2SetInteger", unsafe { slice(value, nvr, "value") });
        inst.set::<i32>(vr, v)
    })
}

/// fmi2SetBoolean.
///
/// # Safety
/// See the module doc.
pub unsafe fn set_boolean<M: Model>(c: Component, vr: *const ValueReference, nvr: usize, value: *const Boolean) -> Status {
    entry::<M>(c, Func::SetBoolean, |inst| {
        // SAFETY: the importer's array of `nvr` value references (module contract).
        let vr = try_arg!(inst, "fmi2SetBoolean", unsafe { slice(vr, nvr, "vr") });
        // SAFETY: the importer's array of `nvr` values (module contract).
        let v = try_arg!(inst, "fmi2SetBoolean", unsafe { slice(value, nvr, "value") });
        if let Some((&r, &x)) = vr.iter().zip(v).find(|(_, &x)| x != FMI2_FALSE && x != FMI2_TRUE) {
            return inst.error(CallError::NotABoolean { vr: r, value: x });
        }
        let b: Vec<bool> = v.iter().map(|&x| x == FMI2_TRUE).collect();
        inst.set::<bool>(vr, &b)
    })
}

/// fmi2SetString.
///
/// # Safety
/// See the module doc.
pub unsafe fn set_string<M: Model>(c: Component, vr: *const ValueReference, nvr: usize, value: *const FmiString) -> Status {
    entry::<M>(c, Func::SetString, |inst| {
        // SAFETY: the importer's array of `nvr` value references (module contract).
        let vr = try_arg!(inst, "fmi2SetString", unsafe { slice(vr, nvr, "vr") });
        // SAFETY: the importer's array of `nvr` string pointers (module contract).
        let ptrs = try_arg!(inst, "fmi2SetString", unsafe { slice(value, nvr, "value") });
        // SAFETY: its elements are NULL or NUL-terminated strings (module contract).
        let vals = try_arg!(inst, "fmi2SetString", unsafe { c_strings(ptrs, "value") });
        inst.set::<String>(vr, &vals)
    })
}

// ── FMU state ────────────────────────────────────────────────────────────

/// Store `snap` in `*slot`, reusing the state already there (FMI 2.0 §2.1.8).
///
/// # Safety
/// `slot` is non-NULL and points to a readable and writable `fmi2FMUstate`.
unsafe fn store_state<M: Model>(slot: *mut FmuState, snap: Snapshot<M>) -> Result<(), String> {
    // SAFETY: non-NULL and readable (caller's contract).
    let cur = unsafe { slot.read() };
    if cur.is_null() {
        let p = Box::into_raw(Box::new(snap)) as FmuState;
        M::interface().states.insert(p as usize);
        // SAFETY: non-NULL and writable (caller's contract).
        unsafe { slot.write(p) };
        Ok(())
    } else {
        match state_box::<M>(cur) {
            Some(b) => {
                *b = snap;
                Ok(())
            }
            None => Err(format!("*FMUstate is neither NULL nor an FMU state of {}", M::IDENTIFIER)),
        }
    }
}

/// fmi2GetFMUstate.
///
/// # Safety
/// See the module doc.
pub unsafe fn get_fmu_state<M: Model>(c: Component, state: *mut FmuState) -> Status {
    entry::<M>(c, Func::GetFmuState, |inst| {
        if state.is_null() {
            return inst.error("fmi2GetFMUstate: FMUstate is NULL");
        }
        let snap = match inst.snapshot() {
            Ok(s) => s,
            Err(st) => return st,
        };
        // SAFETY: non-NULL; the importer's fmi2FMUstate slot (module contract).
        try_arg!(inst, "fmi2GetFMUstate", unsafe { store_state(state, snap) });
        Status::Ok
    })
}

pub fn set_fmu_state<M: Model>(c: Component, state: FmuState) -> Status {
    entry::<M>(c, Func::SetFmuState, |inst| match state_box::<M>(state) {
        Some(b) => inst.restore(b),
        None => inst.error(format!("fmi2SetFMUstate: FMUstate is NULL or not an FMU state of {}", M::IDENTIFIER)),
    })
}

/// fmi2FreeFMUstate.
///
/// # Safety
/// See the module doc.
pub unsafe fn free_fmu_state<M: Model>(c: Component, state: *mut FmuState) -> Status {
    entry::<M>(c, Func::FreeFmuState, |inst| {
        if state.is_null() {
            return inst.error("fmi2FreeFMUstate: FMUstate is NULL");
        }
        // SAFETY: non-NULL; the importer's fmi2FMUstate slot (module contract).
        let cur = unsafe { state.read() };
        if cur.is_null() {
            return Status::Ok;
        }
        if !M::interface().states.remove(cur as usize) {
            return inst.error(format!("fmi2FreeFMUstate: *FMUstate is not an FMU state of {}", M::IDENTIFIER));
        }
        // SAFETY: `cur` was a live state (just removed from the registry) and
        // came from Box::into_raw(Box<Snapshot<M>>) in store_state.
        drop(unsafe { Box::from_raw(cur as *mut Snapshot<M>) });
        // SAFETY: non-NULL and writable (module contract).
        unsafe { state.write(std::ptr::null_mut()) };
        Status::Ok
    })
}

/// fmi2SerializedFMUstateSize.
///
/// # Safety
/// See the module doc.
pub unsafe fn serialized_fmu_state_size<M: Model>(c: Component, state: FmuState, size: *mut usize) -> Status {
    entry::<M>(c, Func::SerializedFmuStateSize, |inst| {
        if size.is_null() {
            return inst.error("fmi2SerializedFMUstateSize: size is NULL");
        }
        let Some(b) = state_box::<M>(state) else {
            return inst.error(format!("fmi2SerializedFMUstateSize: FMUstate is NULL or not an FMU state of {}", M::IDENTIFIER));
        };
        let bytes = match Instance::serialize(b) {
            Ok(b) => b,
            Err(e) => return inst.error(CallError::State { func: "fmi2SerializedFMUstateSize", source: e }),
        };
        // SAFETY: the importer's out-pointer (module contract), checked non-NULL.
        try_arg!(inst, "fmi2SerializedFMUstateSize", unsafe { write_out(size, bytes.len(), "size") });
        Status::Ok
    })
}

/// fmi2SerializeFMUstate.
///
/// # Safety
/// See the module doc.
pub unsafe fn serialize_fmu_state<M: Model>(c: Component, state: FmuState, out: *mut Byte, size: usize) -> Status {
    entry::<M>(c, Func::SerializeFmuState, |inst| {
        let Some(b) = state_box::<M>(state) else {
            return inst.error(format!("fmi2SerializeFMUstate: FMUstate is NULL or not an FMU state of {}", M::IDENTIFIER));
        };
        let bytes = match Instance::serialize(b) {
            Ok(b) => b,
            Err(e) => return inst.error(CallError::State { func: "fmi2SerializeFMUstate", source: e }),
        };
        if size < bytes.len() {
            return inst.error(format!(
                "fmi2SerializeFMUstate: buffer of {size} bytes is smaller than the {} bytes fmi2SerializedFMUstateSize reported",
                bytes.len()
            ));
        }
        // SAFETY: the importer's writable buffer of `size` ≥ bytes.len() bytes (module contract).
        let dst = try_arg!(inst, "fmi2SerializeFMUstate", unsafe { slice_mut(out as *mut u8, bytes.len(), "serializedState") });
        dst.copy_from_slice(&bytes);
        Status::Ok
    })
}

/// fmi2DeSerializeFMUstate.
///
/// # Safety
/// See the module doc.
pub unsafe fn deserialize_fmu_state<M: Model>(c: Component, data: *const Byte, size: usize, state: *mut FmuState) -> Status {
    entry::<M>(c, Func::DeSerializeFmuState, |inst| {
        if state.is_null() {
            return inst.error("fmi2DeSerializeFMUstate: FMUstate is NULL");
        }
        if data.is_null() {
            return inst.error("fmi2DeSerializeFMUstate: serializedState is NULL");
        }
        // SAFETY: the importer's buffer of `size` bytes (module contract).
        let bytes = try_arg!(inst, "fmi2DeSerializeFMUstate", unsafe { slice(data as *const u8, size, "serializedState") });
        let snap = match Instance::<M>::deserialize(bytes) {
            Ok(s) => s,
            Err(e) => return inst.error(CallError::State { func: "fmi2DeSerializeFMUstate", source: e }),
        };
        // SAFETY: non-NULL; the importer's fmi2FMUstate slot (module contract).
        try_arg!(inst, "fmi2DeSerializeFMUstate", unsafe { store_state(state, snap) });
        Status::Ok
    })
}

// ── derivatives (not provided) ───────────────────────────────────────────

pub fn get_directional_derivative<M: Model>(c: Component) -> Status {
    entry::<M>(c, Func::GetDirectionalDerivative, |inst| {
        inst.error("fmi2GetDirectionalDerivative: not provided (providesDirectionalDerivative = false)")
    })
}

pub fn set_real_input_derivatives<M: Model>(c: Component) -> Status {
    entry::<M>(c, Func::SetRealInputDerivatives, |inst| {
        inst.error("fmi2SetRealInputDerivatives: inputs are not interpolated (canInterpolateInputs = false)")
    })
}

pub fn get_real_output_derivatives<M: Model>(c: Component) -> Status {
    entry::<M>(c, Func::GetRealOutputDerivatives, |inst| {
        inst.error("fmi2GetRealOutputDerivatives: not provided (maxOutputDerivativeOrder = 0)")
    })
}

// ── stepping ─────────────────────────────────────────────────────────────

#[inline]
pub fn do_step<M: Model>(c: Component, t: Real, h: Real) -> Status {
    entry::<M>(c, Func::DoStep, |inst| inst.do_step(t, h))
}

pub fn cancel_step<M: Model>(c: Component) -> Status {
    // DoStep is synchronous: the state table never allows this (no step in progress).
    entry::<M>(c, Func::CancelStep, |inst| inst.error("fmi2CancelStep: no asynchronous step in progress"))
}

/// fmi2GetStatus.
///
/// # Safety
/// See the module doc.
pub unsafe fn get_status<M: Model>(c: Component, kind: c_int, value: *mut Status) -> Status {
    entry::<M>(c, Func::GetStatus, |inst| {
        if value.is_null() {
            return inst.error("fmi2GetStatus: value is NULL");
        }
        match StatusKind::from_raw(kind) {
            Some(StatusKind::DoStepStatus) => {
                // SAFETY: the importer's out-pointer (module contract), checked non-NULL.
                try_arg!(inst, "fmi2GetStatus", unsafe { write_out(value, inst.last_step_status(), "value") });
                Status::Ok
            }
            Some(_) => Status::Discard,
            None => inst.error(format!("fmi2GetStatus: {kind} is not an fmi2StatusKind")),
        }
    })
}

/// fmi2GetRealStatus.
///
/// # Safety
/// See the module doc.
pub unsafe fn get_real_status<M: Model>(c: Component, kind: c_int, value: *mut Real) -> Status {
    entry::<M>(c, Func::GetRealStatus, |inst| {
        if value.is_null() {
            return inst.error("fmi2GetRealStatus: value is NULL");
        }
        match StatusKind::from_raw(kind) {
            Some(StatusKind::LastSuccessfulTime) => {
                // SAFETY: the importer's out-pointer (module contract), checked non-NULL.
                try_arg!(inst, "fmi2GetRealStatus", unsafe { write_out(value, inst.time(), "value") });
                Status::Ok
            }
            Some(_) => Status::Discard,
            None => inst.error(format!("fmi2GetRealStatus: {kind} is not an fmi2StatusKind")),
        }
    })
}

pub fn get_integer_status<M: Model>(c: Component, kind: c_int, value: *mut Integer) -> Status {
    entry::<M>(c, Func::GetIntegerStatus, |inst| {
        if value.is_null() {
            return inst.error("fmi2GetIntegerStatus: value is NULL");
        }
        match StatusKind::from_raw(kind) {
            Some(_) => Status::Discard, // no Integer status is defined
            None => inst.error(format!("fmi2GetIntegerStatus: {kind} is not an fmi2StatusKind")),
        }
    })
}

/// fmi2GetBooleanStatus.
///
/// # Safety
/// See the module doc.
pub unsafe fn get_boolean_status<M: Model>(c: Component, kind: c_int, value: *mut Boolean) -> Status {
    entry::<M>(c, Func::GetBooleanStatus, |inst| {
        if value.is_null() {
            return inst.error("fmi2GetBooleanStatus: value is NULL");
        }
        match StatusKind::from_raw(kind) {
            Some(StatusKind::Terminated) => {
                // SAFETY: the importer's out-pointer (module contract), checked non-NULL.
                // The FMU never asks to end the simulation.
                try_arg!(inst, "fmi2GetBooleanStatus", unsafe { write_out(value, FMI2_FALSE, "value") });
                Status::Ok
            }
            Some(_) => Status::Discard,
            None => inst.error(format!("fmi2GetBooleanStatus: {kind} is not an fmi2StatusKind")),
        }
    })
}

pub fn get_string_status<M: Model>(c: Component, kind: c_int, value: *mut FmiString) -> Status {
    entry::<M>(c, Func::GetStringStatus, |inst| {
        if value.is_null() {
            return inst.error("fmi2GetStringStatus: value is NULL");
        }
        match StatusKind::from_raw(kind) {
            Some(_) => Status::Discard, // no asynchronous step, so no pending-status text
            None => inst.error(format!("fmi2GetStringStatus: {kind} is not an fmi2StatusKind")),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::lag::Lag;
    use crate::models::test_lung::TestLung;
    use std::ptr::null_mut;

    /// A registered instance as fmi2Instantiate makes it, but without a
    /// logger (a C-variadic logger cannot be written in stable Rust; with
    /// none, messages are dropped at the flush).
    fn test_instance<M: Model>() -> Component {
        let inst = Instance::<M>::new("t", false, None).unwrap();
        let callbacks = CallbackFunctions {
            logger: None,
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: null_mut(),
        };
        let c = Box::into_raw(Box::new(Handle { callbacks, name: c_text("t"), inst })) as Component;
        M::interface().instances.insert(c as usize);
        c
    }

    /// Pointers the FMU did not hand out — including addresses that fault
    /// when read, so a dereference would crash this test — and freed
    /// instances and states give fmi2Error (fmi2FreeInstance ignores them).
    #[test]
    fn foreign_and_freed_pointers_are_refused_without_being_read() {
        let (vr, mut out) = ([1u32], [0.0f64]);
        for bad in [0usize, 0x10, 0x1000, usize::MAX & !0xf] {
            let c = bad as Component;
            assert_eq!(do_step::<Lag>(c, 0.0, 0.01), Status::Error);
            // SAFETY: vr/out are valid arrays of one element; `c` is what is under test.
            assert_eq!(unsafe { get_real::<Lag>(c, vr.as_ptr(), 1, out.as_mut_ptr()) }, Status::Error);
            assert_eq!(terminate::<Lag>(c), Status::Error);
            free_instance::<Lag>(c);
        }
        let c = test_instance::<Lag>();
        assert_eq!(setup_experiment::<Lag>(c, 0.0, FMI2_FALSE, 0.0), Status::Ok);
        assert_eq!(enter_initialization_mode::<Lag>(c), Status::Ok);
        assert_eq!(exit_initialization_mode::<Lag>(c), Status::Ok);
        assert_eq!(do_step::<Lag>(c, 0.0, 0.01), Status::Ok);
        // a live instance of another model is foreign to this one
        assert_eq!(do_step::<TestLung>(c, 0.01, 0.01), Status::Error);
        free_instance::<TestLung>(c);
        assert_eq!(do_step::<Lag>(c, 0.01, 0.01), Status::Ok, "still live");

        // FMU states: live, foreign, freed
        let mut s: FmuState = null_mut();
        // SAFETY: `s` is a valid fmi2FMUstate slot.
        assert_eq!(unsafe { get_fmu_state::<Lag>(c, &mut s) }, Status::Ok);
        assert!(!s.is_null());
        assert_eq!(set_fmu_state::<Lag>(c, s), Status::Ok);
        assert_eq!(set_fmu_state::<Lag>(c, 0x1000 as FmuState), Status::Error);
        let mut foreign = 0x1000 as FmuState;
        // SAFETY: `foreign` is a valid slot holding a pointer that is not a state.
        assert_eq!(unsafe { free_fmu_state::<Lag>(c, &mut foreign) }, Status::Error);
        let stale = s;
        // SAFETY: `s` is a valid slot holding a live state.
        assert_eq!(unsafe { free_fmu_state::<Lag>(c, &mut s) }, Status::Ok);
        assert!(s.is_null());
        assert_eq!(set_fmu_state::<Lag>(c, stale), Status::Error, "a freed state is refused");
        let mut size = 0usize;
        // SAFETY: `size` is writable; `stale` is what is under test.
        assert_eq!(unsafe { serialized_fmu_state_size::<Lag>(c, stale, &mut size) }, Status::Error);

        // the instance went to the error state through the refused calls; free it
        free_instance::<Lag>(c);
        assert!(Lag::interface().instances.is_empty());
        assert_eq!(do_step::<Lag>(c, 0.02, 0.01), Status::Error, "a freed instance is refused");
        // SAFETY: vr/out are valid arrays of one element; `c` is what is under test.
        assert_eq!(unsafe { get_real::<Lag>(c, vr.as_ptr(), 1, out.as_mut_ptr()) }, Status::Error);
        free_instance::<Lag>(c); // a second free is ignored (no double free)
    }

    #[test]
    fn resource_uri_is_decoded() {
        assert_eq!(file_uri_to_path("file:///tmp/a%20b/resources/"), Some(PathBuf::from("/tmp/a b/resources/")));
        assert_eq!(file_uri_to_path("file:/tmp/x"), Some(PathBuf::from("/tmp/x")));
        assert_eq!(file_uri_to_path("http://x"), None);
        assert_eq!(file_uri_to_path("file:///bad%2"), None);
    }
}
