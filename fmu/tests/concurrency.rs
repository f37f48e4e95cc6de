//! One loaded library, thousands of instances created, stepped and freed on 8 threads at once,
//! several alive per thread and stepped in turn, with FMU state get/set and serialization in
//! the middle: every run's output hash equals the same run done alone, bit for bit.

mod common;

use common::*;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

const THREADS: usize = 8;
/// 2400 in release; the debug build runs a tenth (same coverage of interleavings per thread).
const INSTANCES: usize = if cfg!(debug_assertions) { 240 } else { 2400 };
const STEPS: usize = 60;
const H: f64 = 5e-3;

/// Run `i`: its variant, parameters and inputs all depend on `i`.
struct Run {
    f: Fmu,
    i: usize,
    k: usize,
    hash: u64,
    inputs: Vec<u32>,
    outputs: Vec<u32>,
}

impl Run {
    fn new(i: usize, tables: &[Vec<Var>]) -> Run {
        let variant = i % tables.len();
        let t = &tables[variant];
        let f = Fmu::of(variant, &format!("run{i}"));
        assert_eq!(f.setup(Some(10.0)), OK);
        if has(t, "omega_el_0") {
            assert_eq!(
                f.set_real(&[vr_of(t, "omega_el_0")], &[0.01 * (i % 17) as f64]),
                OK
            );
        }
        if has(t, "el_K_p") {
            assert_eq!(
                f.set_real(&[vr_of(t, "el_K_p")], &[100.0 + (i % 13) as f64]),
                OK
            );
        }
        assert_eq!(f.enter(), OK);
        let inputs = t
            .iter()
            .filter(|v| v.ty == Ty::Real && v.causality == gimbal_fmu::variant::Causality::Input)
            .map(|v| v.vr)
            .collect();
        let outputs = t
            .iter()
            .filter(|v| v.ty == Ty::Real && v.causality == gimbal_fmu::variant::Causality::Output)
            .map(|v| v.vr)
            .collect();
        Run {
            f,
            i,
            k: 0,
            hash: FNV_OFFSET,
            inputs,
            outputs,
        }
    }

    fn inputs_at(&self, t: f64) -> Vec<f64> {
        let phase = self.i as f64 * 0.37;
        (0..self.inputs.len())
            .map(|j| {
                0.05 * ((7.0 + j as f64) * t + phase).sin()
                    + match self.inputs[j] {
                        5 => 9.81,
                        // u_bus, positive: the nominal bus.
                        540 => 28.0,
                        _ => 0.0,
                    }
            })
            .collect()
    }

    /// One step (the first call also exits initialization); false when done.
    fn advance(&mut self) -> bool {
        let t = self.k as f64 * H;
        assert_eq!(self.f.set_real(&self.inputs, &self.inputs_at(t)), OK);
        if self.k == 0 {
            assert_eq!(self.f.exit(), OK);
        }
        if self.k == STEPS / 2 {
            // Round trip through a serialized state into a fresh state, restored.
            let blob = self.f.snapshot();
            unsafe {
                let mut s: State = std::ptr::null_mut();
                assert_eq!(
                    fmi2DeSerializeFMUstate(self.f.c, blob.as_ptr().cast(), blob.len(), &mut s),
                    OK
                );
                assert_eq!(fmi2SetFMUstate(self.f.c, s), OK);
                assert_eq!(fmi2FreeFMUstate(self.f.c, &mut s), OK);
            }
        }
        assert_eq!(
            self.f.step(t, H),
            OK,
            "run {}: {:?}",
            self.i,
            self.f.errors()
        );
        let (s, y) = self.f.get_real(&self.outputs);
        assert_eq!(s, OK);
        hash_reals(&mut self.hash, &y);
        self.k += 1;
        self.k < STEPS
    }
}

fn alone(i: usize, tables: &[Vec<Var>]) -> u64 {
    let mut r = Run::new(i, tables);
    while r.advance() {}
    r.hash
}

#[test]
fn many_instances_on_many_threads_match_the_runs_done_one_by_one() {
    let tables = tables();
    let expected: Vec<u64> = (0..INSTANCES).map(|i| alone(i, &tables)).collect();
    assert!(
        expected
            .iter()
            .collect::<std::collections::HashSet<_>>()
            .len()
            > INSTANCES / 2,
        "runs should differ"
    );

    let got: Vec<AtomicU64> = (0..INSTANCES).map(|_| AtomicU64::new(0)).collect();
    let next = AtomicUsize::new(0);
    std::thread::scope(|s| {
        for th in 0..THREADS {
            let (tables, got, next) = (&tables, &got, &next);
            s.spawn(move || {
                // Up to 1 + th % 4 runs alive at once in this thread, stepped in turn.
                let mut alive: Vec<Run> = vec![];
                loop {
                    while alive.len() < 1 + th % 4 {
                        let i = next.fetch_add(1, Ordering::SeqCst);
                        if i >= INSTANCES {
                            break;
                        }
                        alive.push(Run::new(i, tables));
                    }
                    if alive.is_empty() {
                        break;
                    }
                    let mut j = 0;
                    while j < alive.len() {
                        if alive[j].advance() {
                            j += 1;
                        } else {
                            let r = alive.swap_remove(j);
                            got[r.i].store(r.hash, Ordering::SeqCst);
                        }
                    }
                }
            });
        }
    });
    let mismatches: Vec<usize> = (0..INSTANCES)
        .filter(|&i| got[i].load(Ordering::SeqCst) != expected[i])
        .collect();
    assert!(
        mismatches.is_empty(),
        "{} of {INSTANCES} runs differ on threads, e.g. {:?}",
        mismatches.len(),
        &mismatches[..mismatches.len().min(10)]
    );
    eprintln!("concurrency: {INSTANCES} instances x {STEPS} steps on {THREADS} threads: bit-identical to the runs done one by one");
}
