//! SUNDIALS CVODE as an alternative integrator (cargo feature `cvode`).
//!
//! CVODE's variable-order BDF (orders 1–5) with a Newton iteration whose linear systems are
//! solved by the KLU sparse direct solver. The Jacobian is exact: its sparsity pattern is
//! probed once (every mode switched on, as for diffsol's sparse path), its columns are
//! grouped by a greedy colouring, and each Jacobian evaluation is one forward-mode AD J·v
//! product per colour. The semantics are those of diffsol's path in [`super::integrate`]:
//! one monotone root `θ − θ_next` for the crank events, the driver's stop times through
//! `CVodeSetStopTime`, and after each root or stop the driver changes modes and state and
//! CVODE restarts from the new state (`CVodeReInit`, order 1 again). CVODE is stepped one
//! internal step at a time (`CV_ONE_STEP`) and the driver observes every accepted step
//! through CVODE's own interpolant (`CVodeGetDky`).
//!
//! Bindings: `sundials-sys` 0.6.2 generated against the system's SUNDIALS (Debian 12's
//! `libsundials-dev` 6.4.1, which has KLU). The SUNDIALS 6 API is used (error handler
//! function, `SUNContext_Create` with a null communicator); a SUNDIALS 7 install fails to
//! compile here with a clear message rather than misbehave.

use super::sparsity::{greedy_colouring, probe_columns};
use super::{Driver, Independent, SolverOptions, SolverStats};
use crate::engine::{Engine, Environment, Modes};
use crate::error::SimError;
use std::cell::{Cell, RefCell};
use std::ffi::{CStr, c_char, c_int, c_long, c_void};
use std::marker::PhantomData;
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::time::Instant;
use sundials_sys as sun;

const _: () = assert!(
    sun::SUNDIALS_VERSION_MAJOR == 6,
    "the cvode feature is written against the SUNDIALS 6 API (Debian 12's libsundials-dev 6.4.1)"
);

/// Method name written in the statistics.
pub const METHOD_NAME: &str = "cvode_klu";

/// A Jacobian sparsity pattern in compressed sparse column form, with a column colouring.
///
/// Rows within a column are sorted; the diagonal is always included (CVODE forms
/// `I − γJ` in place in the same matrix, and a missing diagonal entry would make SUNDIALS
/// reallocate the matrix with a different pattern than the one KLU analysed).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ColouredPattern {
    /// Dimension (the matrix is square).
    pub n: usize,
    /// Column pointers, `n + 1` entries.
    pub col_ptr: Vec<usize>,
    /// Row index of each non-zero.
    pub row_idx: Vec<usize>,
    /// Colour of each column, `0..n_colours`.
    pub colour: Vec<usize>,
    /// Number of colours (J·v products per Jacobian).
    pub n_colours: usize,
}

impl ColouredPattern {
    /// Build the pattern from the rows of each column (any order, duplicates allowed) and
    /// colour it with [`greedy_colouring`].
    pub fn from_columns(mut cols: Vec<Vec<usize>>) -> Self {
        let n = cols.len();
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for (j, rows) in cols.iter_mut().enumerate() {
            rows.push(j);
            rows.sort_unstable();
            rows.dedup();
            row_idx.extend_from_slice(rows);
            col_ptr.push(row_idx.len());
        }
        let colour = greedy_colouring(&cols);
        let n_colours = colour.iter().map(|c| c + 1).max().unwrap_or(0);
        Self { n, col_ptr, row_idx, colour, n_colours }
    }

    /// Number of stored non-zeros.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// The rows of column `j`.
    pub fn rows(&self, j: usize) -> &[usize] {
        &self.row_idx[self.col_ptr[j]..self.col_ptr[j + 1]]
    }
}

/// What CVODE's callbacks reach through their `user_data` pointer.
struct Callbacks<'a> {
    engine: &'a Engine,
    env: &'a Environment,
    modes: &'a RefCell<Modes>,
    n: usize,
    pattern: ColouredPattern,
    /// Products of several colours per right-hand-side pass (see `jacobian_cache`).
    jac_cache: RefCell<super::jacobian_cache::JacobianCache>,
    /// Seed and product of one colour.
    v: RefCell<Vec<f64>>,
    jv: RefCell<Vec<f64>>,
    /// The first state whose rate came out non-finite (trial states included).
    non_finite: Cell<Option<usize>>,
    jac_v_evals: Cell<usize>,
    /// CVODE's messages (error handler), the last few kept.
    messages: RefCell<Vec<String>>,
    warnings: Cell<usize>,
    /// A panic caught in a callback, re-raised once CVODE has returned.
    panic: RefCell<Option<Box<dyn std::any::Any + Send>>>,
}

impl Callbacks<'_> {
    fn rhs(&self, t: f64, x: &[f64], out: &mut [f64]) -> c_int {
        self.engine.rhs(self.env, &self.modes.borrow(), t, x, out);
        match out.iter().position(|v| !v.is_finite()) {
            None => 0,
            Some(i) => {
                if self.non_finite.get().is_none() {
                    self.non_finite.set(Some(i));
                }
                // Recoverable: CVODE retries the step with a smaller h.
                1
            }
        }
    }

    /// The exact J·v by forward-mode AD, as in `integrate`'s `jac_v` closure (through the same
    /// colour-batching cache).
    fn jac_v(&self, t: f64, x: &[f64], v: &[f64], out: &mut [f64]) {
        self.jac_cache.borrow_mut().jac_v(self.engine, self.env, &self.modes.borrow(), t, x, v, out);
        self.jac_v_evals.set(self.jac_v_evals.get() + 1);
    }

    /// Fill a CSC matrix (pattern and values) with the Jacobian at `(t, x)`: one J·v per
    /// colour, each product scattered to the columns of that colour. Returns 1
    /// (recoverable) if an entry is non-finite.
    fn jacobian(
        &self,
        t: f64,
        x: &[f64],
        col_ptr: &mut [sun::sunindextype],
        rows: &mut [sun::sunindextype],
        data: &mut [f64],
    ) -> c_int {
        let p = &self.pattern;
        for (d, s) in col_ptr.iter_mut().zip(&p.col_ptr) {
            *d = *s as sun::sunindextype;
        }
        for (d, s) in rows.iter_mut().zip(&p.row_idx) {
            *d = *s as sun::sunindextype;
        }
        let (mut v, mut jv) = (self.v.borrow_mut(), self.jv.borrow_mut());
        for c in 0..p.n_colours {
            for j in 0..p.n {
                v[j] = if p.colour[j] == c { 1.0 } else { 0.0 };
            }
            self.jac_v(t, x, &v, &mut jv);
            for j in (0..p.n).filter(|&j| p.colour[j] == c) {
                let span = p.col_ptr[j]..p.col_ptr[j + 1];
                for (d, &r) in data[span.clone()].iter_mut().zip(&p.row_idx[span]) {
                    *d = jv[r];
                }
            }
        }
        if data[..p.nnz()].iter().all(|v| v.is_finite()) { 0 } else { 1 }
    }

    /// Run a callback body, turning a panic into CVODE's unrecoverable error (-1); the panic
    /// is re-raised by the step loop once CVODE has returned (unwinding through C is not
    /// allowed).
    fn guarded(&self, f: impl FnOnce() -> c_int) -> c_int {
        match catch_unwind(AssertUnwindSafe(f)) {
            Ok(r) => r,
            Err(p) => {
                self.panic.borrow_mut().get_or_insert(p);
                -1
            }
        }
    }
}

/// A CVODE right-hand side: `ydot = f(t, y)`.
unsafe extern "C" fn rhs_fn(t: f64, y: sun::N_Vector, ydot: sun::N_Vector, ud: *mut c_void) -> c_int {
    // SAFETY: `ud` is the `Callbacks` that outlives the CVODE memory; `y` and `ydot` are
    // distinct serial vectors of length n.
    let cb = unsafe { &*(ud as *const Callbacks) };
    let (x, out) = unsafe {
        (
            std::slice::from_raw_parts(sun::N_VGetArrayPointer(y), cb.n),
            std::slice::from_raw_parts_mut(sun::N_VGetArrayPointer(ydot), cb.n),
        )
    };
    cb.guarded(|| cb.rhs(t, x, out))
}

/// The crank-event root `θ − θ_next`.
unsafe extern "C" fn root_fn(_t: f64, y: sun::N_Vector, g: *mut f64, ud: *mut c_void) -> c_int {
    // SAFETY: as in `rhs_fn`; `g` has one entry (one root function).
    let cb = unsafe { &*(ud as *const Callbacks) };
    let x = unsafe { std::slice::from_raw_parts(sun::N_VGetArrayPointer(y), cb.n) };
    cb.guarded(|| {
        unsafe { *g = cb.modes.borrow().event_function(cb.engine, x) };
        0
    })
}

/// The exact Jacobian into CVODE's CSC matrix (CVODE zeroes pattern and values before it
/// calls this, so both are written).
unsafe extern "C" fn jac_fn(
    t: f64,
    y: sun::N_Vector,
    _fy: sun::N_Vector,
    jac: sun::SUNMatrix,
    ud: *mut c_void,
    _t1: sun::N_Vector,
    _t2: sun::N_Vector,
    _t3: sun::N_Vector,
) -> c_int {
    // SAFETY: as in `rhs_fn`; `jac` is the n × n CSC matrix created with the pattern's nnz
    // (checked below before slicing).
    let cb = unsafe { &*(ud as *const Callbacks) };
    let nnz = cb.pattern.nnz();
    if unsafe { sun::SUNSparseMatrix_NNZ(jac) } < nnz as sun::sunindextype {
        cb.messages.borrow_mut().push(format!("Jacobian matrix holds fewer than the pattern's {nnz} non-zeros"));
        return -1;
    }
    let (x, col_ptr, rows, data) = unsafe {
        (
            std::slice::from_raw_parts(sun::N_VGetArrayPointer(y), cb.n),
            std::slice::from_raw_parts_mut(sun::SUNSparseMatrix_IndexPointers(jac), cb.n + 1),
            std::slice::from_raw_parts_mut(sun::SUNSparseMatrix_IndexValues(jac), nnz),
            std::slice::from_raw_parts_mut(sun::SUNSparseMatrix_Data(jac), nnz),
        )
    };
    cb.guarded(|| cb.jacobian(t, x, col_ptr, rows, data))
}

/// CVODE's error handler: keep the message for the failure report instead of printing it.
unsafe extern "C" fn error_fn(
    code: c_int,
    module: *const c_char,
    function: *const c_char,
    msg: *mut c_char,
    ud: *mut c_void,
) {
    // SAFETY: `ud` is the `Callbacks`; the strings are CVODE's NUL-terminated messages.
    let cb = unsafe { &*(ud as *const Callbacks) };
    let text = |p: *const c_char| {
        if p.is_null() { String::new() } else { unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned() }
    };
    let line = format!("{} {}: {}", text(module), text(function), text(msg));
    if code == sun::CV_WARNING {
        cb.warnings.set(cb.warnings.get() + 1);
    }
    let mut m = cb.messages.borrow_mut();
    if m.len() >= 8 {
        m.remove(0);
    }
    m.push(line);
}

/// The name of a CVODE return flag.
fn flag_name(flag: c_int) -> &'static str {
    match flag {
        sun::CV_TOO_MUCH_WORK => "CV_TOO_MUCH_WORK",
        sun::CV_TOO_MUCH_ACC => "CV_TOO_MUCH_ACC",
        sun::CV_ERR_FAILURE => "CV_ERR_FAILURE",
        sun::CV_CONV_FAILURE => "CV_CONV_FAILURE",
        sun::CV_LINIT_FAIL => "CV_LINIT_FAIL",
        sun::CV_LSETUP_FAIL => "CV_LSETUP_FAIL",
        sun::CV_LSOLVE_FAIL => "CV_LSOLVE_FAIL",
        sun::CV_RHSFUNC_FAIL => "CV_RHSFUNC_FAIL",
        sun::CV_FIRST_RHSFUNC_ERR => "CV_FIRST_RHSFUNC_ERR",
        sun::CV_REPTD_RHSFUNC_ERR => "CV_REPTD_RHSFUNC_ERR",
        sun::CV_UNREC_RHSFUNC_ERR => "CV_UNREC_RHSFUNC_ERR",
        sun::CV_RTFUNC_FAIL => "CV_RTFUNC_FAIL",
        sun::CV_MEM_FAIL => "CV_MEM_FAIL",
        sun::CV_MEM_NULL => "CV_MEM_NULL",
        sun::CV_ILL_INPUT => "CV_ILL_INPUT",
        sun::CV_NO_MALLOC => "CV_NO_MALLOC",
        sun::CV_BAD_K => "CV_BAD_K",
        sun::CV_BAD_T => "CV_BAD_T",
        sun::CV_BAD_DKY => "CV_BAD_DKY",
        sun::CV_TOO_CLOSE => "CV_TOO_CLOSE",
        _ => "CVODE error",
    }
}

/// CVODE's counters since the last (re)initialisation.
#[derive(Clone, Copy, Debug, Default)]
struct Counters {
    steps: c_long,
    rhs: c_long,
    error_test_fails: c_long,
    lin_setups: c_long,
    nonlin_iters: c_long,
    nonlin_fails: c_long,
    jac: c_long,
}

impl Counters {
    fn add(&mut self, o: &Counters) {
        self.steps += o.steps;
        self.rhs += o.rhs;
        self.error_test_fails += o.error_test_fails;
        self.lin_setups += o.lin_setups;
        self.nonlin_iters += o.nonlin_iters;
        self.nonlin_fails += o.nonlin_fails;
        self.jac += o.jac;
    }
}

/// The SUNDIALS objects of one integration, freed in reverse order on drop.
struct Cvode<'c> {
    ctx: sun::SUNContext,
    mem: *mut c_void,
    y: sun::N_Vector,
    atol: sun::N_Vector,
    work: sun::N_Vector,
    mat: sun::SUNMatrix,
    ls: sun::SUNLinearSolver,
    n: usize,
    /// Counters of the integrations before the last `CVodeReInit` (which zeroes CVODE's own).
    done: Counters,
    _cb: PhantomData<&'c Callbacks<'c>>,
}

impl Drop for Cvode<'_> {
    fn drop(&mut self) {
        // SAFETY: each pointer was created by SUNDIALS here and is freed once; null ones skipped.
        unsafe {
            if !self.mem.is_null() {
                sun::CVodeFree(&mut self.mem);
            }
            if !self.ls.is_null() {
                sun::SUNLinSolFree(self.ls);
            }
            if !self.mat.is_null() {
                sun::SUNMatDestroy(self.mat);
            }
            for v in [self.y, self.atol, self.work] {
                if !v.is_null() {
                    sun::N_VDestroy(v);
                }
            }
            if !self.ctx.is_null() {
                sun::SUNContext_Free(&mut self.ctx);
            }
        }
    }
}

impl<'c> Cvode<'c> {
    /// Create CVODE (BDF, Newton, KLU on the pattern's CSC matrix, exact Jacobian, one root,
    /// scalar rtol and a vector atol) at `(t0, y0)`. The error is CVODE's message.
    fn new(cb: &'c Callbacks<'c>, t0: f64, y0: &[f64], rtol: f64, atol: &[f64]) -> Result<Self, String> {
        let n = y0.len();
        let ud = cb as *const Callbacks as *mut c_void;
        let mut s = Cvode {
            ctx: std::ptr::null_mut(),
            mem: std::ptr::null_mut(),
            y: std::ptr::null_mut(),
            atol: std::ptr::null_mut(),
            work: std::ptr::null_mut(),
            mat: std::ptr::null_mut(),
            ls: std::ptr::null_mut(),
            n,
            done: Counters::default(),
            _cb: PhantomData,
        };
        let fail = |what: &str| {
            let m = cb.messages.borrow();
            format!("CVODE setup: {what} failed{}", m.last().map(|l| format!(": {l}")).unwrap_or_default())
        };
        let check = |flag: c_int, what: &str| {
            if flag < 0 { Err(format!("{} ({})", fail(what), flag_name(flag))) } else { Ok(()) }
        };
        // SAFETY: plain SUNDIALS constructors; every result is checked before use, and the
        // slices written have the vectors' length n.
        unsafe {
            check(sun::SUNContext_Create(std::ptr::null_mut(), &mut s.ctx), "SUNContext_Create")?;
            s.y = sun::N_VNew_Serial(n as sun::sunindextype, s.ctx);
            s.atol = sun::N_VNew_Serial(n as sun::sunindextype, s.ctx);
            s.work = sun::N_VNew_Serial(n as sun::sunindextype, s.ctx);
            if s.y.is_null() || s.atol.is_null() || s.work.is_null() {
                return Err(fail("N_VNew_Serial"));
            }
            std::slice::from_raw_parts_mut(sun::N_VGetArrayPointer(s.y), n).copy_from_slice(y0);
            std::slice::from_raw_parts_mut(sun::N_VGetArrayPointer(s.atol), n).copy_from_slice(atol);
            let nnz = cb.pattern.nnz() as sun::sunindextype;
            s.mat =
                sun::SUNSparseMatrix(n as sun::sunindextype, n as sun::sunindextype, nnz, sun::CSC_MAT as c_int, s.ctx);
            if s.mat.is_null() {
                return Err(fail("SUNSparseMatrix"));
            }
            s.ls = sun::SUNLinSol_KLU(s.y, s.mat, s.ctx);
            if s.ls.is_null() {
                return Err(fail("SUNLinSol_KLU"));
            }
            s.mem = sun::CVodeCreate(sun::CV_BDF, s.ctx);
            if s.mem.is_null() {
                return Err(fail("CVodeCreate"));
            }
            check(sun::CVodeSetErrHandlerFn(s.mem, Some(error_fn), ud), "CVodeSetErrHandlerFn")?;
            check(sun::CVodeSetUserData(s.mem, ud), "CVodeSetUserData")?;
            check(sun::CVodeInit(s.mem, Some(rhs_fn), t0, s.y), "CVodeInit")?;
            check(sun::CVodeSVtolerances(s.mem, rtol, s.atol), "CVodeSVtolerances")?;
            check(sun::CVodeSetLinearSolver(s.mem, s.ls, s.mat), "CVodeSetLinearSolver")?;
            check(sun::CVodeSetJacFn(s.mem, Some(jac_fn)), "CVodeSetJacFn")?;
            check(sun::CVodeSetMaxNumSteps(s.mem, c_long::MAX / 2), "CVodeSetMaxNumSteps")?;
            check(sun::CVodeRootInit(s.mem, 1, Some(root_fn)), "CVodeRootInit")?;
            // θ only increases: only upward crossings are events.
            let mut dir = [1 as c_int];
            check(sun::CVodeSetRootDirection(s.mem, dir.as_mut_ptr()), "CVodeSetRootDirection")?;
        }
        Ok(s)
    }

    fn y(&self) -> Vec<f64> {
        // SAFETY: `y` is a serial vector of length n.
        unsafe { std::slice::from_raw_parts(sun::N_VGetArrayPointer(self.y), self.n) }.to_vec()
    }

    /// The k-th derivative of CVODE's interpolant at `t` (within the last step).
    fn dky(&self, t: f64, k: c_int) -> Result<Vec<f64>, c_int> {
        // SAFETY: `work` is a serial vector of length n owned here.
        unsafe {
            let flag = sun::CVodeGetDky(self.mem, t, k, self.work);
            if flag < 0 {
                return Err(flag);
            }
            Ok(std::slice::from_raw_parts(sun::N_VGetArrayPointer(self.work), self.n).to_vec())
        }
    }

    /// Restart at `(t, y)`: order 1, new initial step, root finder re-armed. CVODE zeroes its
    /// counters here, so they are banked first.
    fn reinit(&mut self, t: f64, y: &[f64]) -> c_int {
        let c = self.counters();
        self.done.add(&c);
        // SAFETY: `y` (length n) is copied into CVODE's own vector.
        unsafe {
            std::slice::from_raw_parts_mut(sun::N_VGetArrayPointer(self.y), self.n).copy_from_slice(y);
            sun::CVodeReInit(self.mem, t, self.y)
        }
    }

    /// CVODE's counters since the last (re)initialisation.
    fn counters(&self) -> Counters {
        let mut c = Counters::default();
        // SAFETY: getters writing one long each; the memory is initialised.
        unsafe {
            sun::CVodeGetNumSteps(self.mem, &mut c.steps);
            sun::CVodeGetNumRhsEvals(self.mem, &mut c.rhs);
            sun::CVodeGetNumErrTestFails(self.mem, &mut c.error_test_fails);
            sun::CVodeGetNumLinSolvSetups(self.mem, &mut c.lin_setups);
            sun::CVodeGetNumNonlinSolvIters(self.mem, &mut c.nonlin_iters);
            sun::CVodeGetNumNonlinSolvConvFails(self.mem, &mut c.nonlin_fails);
            sun::CVodeGetNumJacEvals(self.mem, &mut c.jac);
        }
        c
    }

    /// All counters of this integration.
    fn totals(&self) -> Counters {
        let mut c = self.done;
        c.add(&self.counters());
        c
    }
}

/// Integrate with CVODE + KLU from `(t0, y0)` until the driver is finished. Same contract as
/// [`super::integrate`]: results observed before a failure stay with the driver.
pub fn integrate_cvode(
    engine: &Engine,
    env: &Environment,
    modes: &RefCell<Modes>,
    t0: f64,
    y0: &[f64],
    opts: &SolverOptions,
    driver: &mut dyn Driver,
) -> (SolverStats, Result<(), SimError>) {
    let start = Instant::now();
    let n = y0.len();
    let mut stats = SolverStats { method: METHOD_NAME.into(), rtol: opts.rtol, atol: opts.atol, ..Default::default() };
    let zeros = vec![0.0; n];
    if !(opts.rtol > 0.0 && opts.rtol.is_finite()) {
        let msg = format!("CVODE needs a positive, finite rtol (got {})", opts.rtol);
        return (stats, Err(driver.failure(t0, y0, &zeros, msg, None)));
    }
    if opts.independent == Independent::CrankAngle {
        let msg = "CVODE integrates in time only (crank_angle is a BDF option)".to_string();
        return (stats, Err(driver.failure(t0, y0, &zeros, msg, None)));
    }
    let atol: Vec<f64> = engine.layout.nominal.iter().map(|v| v * opts.atol).collect();
    let mut cb = Callbacks {
        engine,
        env,
        modes,
        n,
        pattern: ColouredPattern::from_columns(vec![Vec::new(); n]),
        jac_cache: RefCell::new(Default::default()),
        v: RefCell::new(vec![0.0; n]),
        jv: RefCell::new(vec![0.0; n]),
        non_finite: Cell::new(None),
        jac_v_evals: Cell::new(0),
        messages: RefCell::new(Vec::new()),
        warnings: Cell::new(0),
        panic: RefCell::new(None),
    };
    // The pattern, probed once with every mode on so every coupling is in it.
    let saved = modes.borrow().clone();
    modes.borrow_mut().all_on();
    let cols = probe_columns(n, |v, out| {
        super::sparsity::probe_jac_v(engine, env, &modes.borrow(), t0, y0, v, out);
    });
    *modes.borrow_mut() = saved;
    // The products of CVODE's colours are summed from the whole Jacobian, evaluated by the
    // cache's split colouring (19 colours instead of 26 on the MWM).
    cb.jac_cache.borrow_mut().set_pattern(engine, cols.clone());
    cb.pattern = ColouredPattern::from_columns(cols);
    let result = match Cvode::new(&cb, t0, y0, opts.rtol, &atol) {
        Err(msg) => Err(driver.failure(t0, y0, &zeros, msg, None)),
        Ok(mut cv) => {
            let r = drive(&mut cv, &cb, t0, driver, &mut stats);
            let c = cv.totals();
            stats.steps = c.steps as usize;
            stats.rejected_steps = c.error_test_fails as usize;
            stats.rhs_evals = c.rhs as usize;
            stats.jacobian_evals = c.jac as usize;
            stats.lu_factorizations = c.lin_setups as usize;
            stats.nonlinear_iterations = c.nonlin_iters as usize;
            stats.nonlinear_failures = c.nonlin_fails as usize;
            r
        }
    };
    stats.jac_v_evals = cb.jac_v_evals.get();
    stats.wall_time_s = start.elapsed().as_secs_f64();
    (stats, result)
}

/// The step loop: one internal CVODE step per call, every step observed, restarts after
/// roots and stop times.
fn drive(
    cv: &mut Cvode<'_>,
    cb: &Callbacks<'_>,
    t0: f64,
    driver: &mut dyn Driver,
    stats: &mut SolverStats,
) -> Result<(), SimError> {
    let mut t = t0;
    let mut t_prev = t0;
    let mut stop: Option<f64> = None;
    let cause = |flag: c_int, what: &str| {
        let m = cb.messages.borrow();
        let w = cb.warnings.get();
        format!(
            "CVODE {what} returned {} ({flag}){}{}",
            flag_name(flag),
            m.last().map(|l| format!(": {l}")).unwrap_or_default(),
            if w > 0 { format!(" ({w} CVODE warnings before)") } else { String::new() }
        )
    };
    loop {
        if driver.finished(t) {
            return Ok(());
        }
        if stop.is_none()
            && let Some(ts) = driver.next_stop(t)
            && ts > t
        {
            // SAFETY: the memory is initialised.
            let flag = unsafe { sun::CVodeSetStopTime(cv.mem, ts) };
            if flag < 0 {
                return Err(driver.failure(t, &cv.y(), &[], cause(flag, "CVodeSetStopTime"), cb.non_finite.get()));
            }
            stop = Some(ts);
        }
        // In one-step mode `tout` only sets the direction and bounds the first step after a
        // (re)start; it must not be within round-off of t.
        let tout = stop.map_or(t + 1.0, |ts| ts.max(t + 1e-6));
        let mut tret = t;
        // SAFETY: `y` is CVODE's output vector of length n.
        let flag = unsafe { sun::CVode(cv.mem, tout, cv.y, &mut tret, sun::CV_ONE_STEP) };
        if let Some(p) = cb.panic.borrow_mut().take() {
            resume_unwind(p);
        }
        if flag < 0 {
            let mut tc = tret;
            // SAFETY: getter writing one double.
            unsafe { sun::CVodeGetCurrentTime(cv.mem, &mut tc) };
            let y = cv.y();
            let dy = cv.dky(tc, 1).unwrap_or_else(|_| vec![0.0; y.len()]);
            return Err(driver.failure(tc, &y, &dy, cause(flag, "CVode"), cb.non_finite.get()));
        }
        observe(cv, cb, driver, t_prev, tret)?;
        t_prev = tret;
        t = tret;
        let mut y = cv.y();
        match flag {
            sun::CV_ROOT_RETURN => {
                driver.on_event(tret, &mut y)?;
                stats.events += 1;
            }
            sun::CV_TSTOP_RETURN => {
                driver.on_stop(tret, &mut y)?;
            }
            _ => continue,
        }
        // The modes (and maybe the state) changed: restart from the new state. The stop
        // time is asked for again (the driver's may have moved).
        let flag = cv.reinit(tret, &y);
        if flag < 0 {
            return Err(driver.failure(tret, &y, &[], cause(flag, "CVodeReInit"), cb.non_finite.get()));
        }
        stop = None;
    }
}

/// Let the driver observe the accepted step (t0, t1] through CVODE's interpolant; an
/// interpolation failure ends the run with a report rather than a silent gap.
fn observe(cv: &Cvode<'_>, cb: &Callbacks<'_>, driver: &mut dyn Driver, t0: f64, t1: f64) -> Result<(), SimError> {
    let failed = RefCell::new(None::<String>);
    let mut interp = |t: f64| match cv.dky(t, 0) {
        Ok(v) => v,
        Err(flag) => {
            failed.borrow_mut().get_or_insert_with(|| {
                format!("interpolation at t = {t} s failed: CVodeGetDky returned {} ({flag})", flag_name(flag))
            });
            cv.y()
        }
    };
    driver.observe(t0, t1, &mut interp)?;
    match failed.into_inner() {
        None => Ok(()),
        Some(msg) => Err(driver.failure(t1, &cv.y(), &[], msg, cb.non_finite.get())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colouring_separates_columns_that_share_a_row() {
        // Tridiagonal 7×7: three colours, j mod 3.
        let n: usize = 7;
        let cols: Vec<Vec<usize>> = (0..n).map(|j| (j.saturating_sub(1)..(j + 2).min(n)).collect()).collect();
        let p = ColouredPattern::from_columns(cols);
        assert_eq!(p.n_colours, 3);
        for j in 0..n {
            assert_eq!(p.colour[j], j % 3);
        }
        // No two columns of a colour share a row.
        for a in 0..n {
            for b in a + 1..n {
                if p.colour[a] == p.colour[b] {
                    assert!(p.rows(a).iter().all(|r| !p.rows(b).contains(r)), "columns {a} and {b}");
                }
            }
        }
    }

    #[test]
    fn pattern_adds_the_diagonal_and_sorts_rows() {
        let p = ColouredPattern::from_columns(vec![vec![2, 2], vec![], vec![0]]);
        assert_eq!(p.col_ptr, vec![0, 2, 3, 5]);
        assert_eq!(p.row_idx, vec![0, 2, 1, 0, 2]);
        // Column 0 and 2 share rows 0 and 2; column 1 shares nothing.
        assert_ne!(p.colour[0], p.colour[2]);
        assert_eq!(p.colour[1], 0);
    }

    #[test]
    fn probing_and_colouring_recover_a_jacobian_exactly() {
        // f(x) = A x with a fixed sparse A; J·v = A v. Recover A through the coloured products.
        let n = 6;
        let a = |i: usize, j: usize| {
            if i == j || (i + 2) % n == j || (i * 3 + 1) % n == j { (1 + i + 10 * j) as f64 } else { 0.0 }
        };
        let mul = |v: &[f64], out: &mut [f64]| {
            for (i, o) in out.iter_mut().enumerate() {
                // Structural zeros are skipped, as AD skips what does not depend on x_j.
                *o = (0..n).filter(|&j| a(i, j) != 0.0).map(|j| a(i, j) * v[j]).sum();
            }
        };
        let p = ColouredPattern::from_columns(probe_columns(n, mul));
        assert!(p.n_colours < n);
        let mut data = vec![0.0; p.nnz()];
        let (mut v, mut jv) = (vec![0.0; n], vec![0.0; n]);
        for c in 0..p.n_colours {
            for (vj, &cj) in v.iter_mut().zip(&p.colour) {
                *vj = if cj == c { 1.0 } else { 0.0 };
            }
            mul(&v, &mut jv);
            for j in (0..n).filter(|&j| p.colour[j] == c) {
                let span = p.col_ptr[j]..p.col_ptr[j + 1];
                for (d, &r) in data[span.clone()].iter_mut().zip(&p.row_idx[span]) {
                    *d = jv[r];
                }
            }
        }
        for j in 0..n {
            let span = p.col_ptr[j]..p.col_ptr[j + 1];
            for (&d, &r) in data[span.clone()].iter().zip(&p.row_idx[span]) {
                assert_eq!(d, a(r, j));
            }
            // Every structural non-zero is in the pattern.
            for i in 0..n {
                assert!(a(i, j) == 0.0 || p.rows(j).contains(&i));
            }
        }
    }
}
