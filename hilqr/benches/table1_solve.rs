//! Speed target: a Table I 1-bounce solve (optimum 1 bounce, seeded 1 bounce, Ξ, N = 1000,
//! Δ = 1 ms) on one core. Solver and buffers are built in setup; the timed call is one full
//! solve from the seed rollout to convergence (no allocation inside its iteration loop).

use criterion::{criterion_group, criterion_main, Criterion};
use hilqr::systems::bouncing_ball::{table1_problem, Table1Method};
use hilqr::systems::BallMode;
use std::hint::black_box;

fn table1_one_bounce(c: &mut Criterion) {
    let (mut solver, x0, seed) = table1_problem(1, 1, Table1Method::Xi);
    let report = solver.solve(&x0, BallMode::Falling, &seed).unwrap();
    println!("Table I 1-1 Ξ: N = {}, {} iterations, J = {:.3}, {:?}", solver.horizon(), report.iterations, report.cost, report.status);
    c.bench_function("table1_1bounce_xi_n1000", |b| {
        b.iter(|| black_box(solver.solve(black_box(&x0), BallMode::Falling, black_box(&seed)).unwrap().cost))
    });
    let (mut exact, x0, seed) = table1_problem(1, 1, Table1Method::Xi);
    exact.settings.integrator.method = hilqr::StepMethod::Exact;
    c.bench_function("table1_1bounce_xi_n1000_exact_flow", |b| {
        b.iter(|| black_box(exact.solve(black_box(&x0), BallMode::Falling, black_box(&seed)).unwrap().cost))
    });
}

criterion_group!(benches, table1_one_bounce);
criterion_main!(benches);
