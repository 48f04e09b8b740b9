//! The hot paths of `trilimb bench` (the table in `commands/src/bench.rs`)
//! under criterion, one benchmark each: `cargo bench -p trilimb-commands`,
//! or `-- 'rhs'` for those whose name matches.

use criterion::{Criterion, criterion_group, criterion_main};
use trilimb_commands::bench::{Timing, hot_paths};

fn benches(c: &mut Criterion) {
    for mut hp in hot_paths(false).expect("the hot paths build") {
        let mut g = c.benchmark_group("hot paths");
        if let Timing::BestOf(_) = hp.timing {
            // Calls of a second and more: criterion's minimum sample.
            g.sample_size(10);
        }
        g.bench_function(&hp.name, |b| b.iter(|| (hp.call)()));
        g.finish();
    }
}

criterion_group!(hot_paths_group, benches);
criterion_main!(hot_paths_group);
