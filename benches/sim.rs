//! Benchmarks of the simulated functional layer (issue 6): one tick of the paper's 2D
//! loop (laser, `Segs`, `Avoid`, `Control`) and of its 3D loop (stereo, `DTM`,
//! `3DPath`, `Control`), a DTM merge, a traversability-map merge with `Nav`'s mode
//! selection, and a whole `reach` mission on virtual time (agents, runtime and
//! simulator together) in simulated ticks per second.
//!
//! Each tick is measured from a state reached by driving the loop for a while, so the
//! maps hold what they hold in a mission, not an empty grid.
//!
//! Run: `cargo bench --bench sim`. Figures: `BENCHMARKS.md`.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use roar_rover::agents::TICK;
use roar_rover::mission::{MissionOptions, run_mission_blocking, scenario};
use roar_rover::sim::{
    ArcPlanner, Avoid, Dtm, ModeSelector, PathError, Preset, SegmentMap, Simulator, TravMap,
};

/// Ticks driven before measuring, so that the maps are populated (5 s).
const WARM_TICKS: usize = 50;

/// One tick of the 2D loop, the simulator's step included.
fn tick_2d(sim: &mut Simulator, map: &mut SegmentMap, avoid: &Avoid) {
    let pose = sim.localise();
    if let Ok(scan) = sim.laser_scan() {
        map.merge_scan(&scan);
    }
    let goal = sim.world().goal;
    if sim
        .command_velocity(avoid.command(map, &pose, &goal))
        .is_err()
    {
        sim.stop();
    }
    let _ = sim.step(TICK);
}

/// One tick of the 3D loop, the simulator's step included.
fn tick_3d(sim: &mut Simulator, dtm: &mut Dtm, planner: &ArcPlanner) {
    let pose = sim.localise();
    if let Ok(patch) = sim.stereo_acquire() {
        dtm.merge(&patch);
    }
    let goal = sim.world().goal;
    match sim.select_arc(planner, dtm, &pose, &goal) {
        Ok(arc) => {
            if sim.follow_arc(arc).is_err() {
                sim.stop();
            }
        }
        Err(PathError::NotFound) => sim.stop(),
    }
    let _ = sim.step(TICK);
}

fn bench_loops(c: &mut Criterion) {
    let mut group = c.benchmark_group("loop_tick");
    let mut sim = Simulator::preset(Preset::Reach, 1);
    let (mut map, avoid) = (SegmentMap::new(), Avoid::default());
    for _ in 0..WARM_TICKS {
        tick_2d(&mut sim, &mut map, &avoid);
    }
    group.bench_function("2d", |b| {
        b.iter_batched_ref(
            || (sim.clone(), map.clone()),
            |(sim, map)| tick_2d(black_box(sim), map, &avoid),
            criterion::BatchSize::SmallInput,
        )
    });

    let mut sim = Simulator::preset(Preset::Rough, 1);
    let (mut dtm, planner) = (Dtm::for_world(sim.world()), ArcPlanner::default());
    for _ in 0..WARM_TICKS {
        tick_3d(&mut sim, &mut dtm, &planner);
    }
    group.bench_function("3d", |b| {
        b.iter_batched_ref(
            || (sim.clone(), dtm.clone()),
            |(sim, dtm)| tick_3d(black_box(sim), dtm, &planner),
            criterion::BatchSize::SmallInput,
        )
    });
    group.finish();
}

fn bench_maps(c: &mut Criterion) {
    let mut sim = Simulator::preset(Preset::Rough, 1);
    let mut dtm = Dtm::for_world(sim.world());
    let mut trav = TravMap::for_world(sim.world());
    let planner = ArcPlanner::default();
    for _ in 0..WARM_TICKS {
        tick_3d(&mut sim, &mut dtm, &planner);
        if let Ok(patch) = sim.stereo_acquire() {
            trav.merge(&patch);
        }
    }
    let Ok(patch) = sim.stereo_acquire() else {
        panic!("the bench streams in normal light");
    };
    let mut group = c.benchmark_group("maps");
    group.bench_function("dtm_merge", |b| {
        b.iter_batched_ref(
            || dtm.clone(),
            |dtm| dtm.merge(black_box(&patch)),
            criterion::BatchSize::SmallInput,
        )
    });
    let pose = sim.localise();
    let goal = sim.world().goal;
    group.bench_function("travmap_merge_and_mode", |b| {
        b.iter_batched_ref(
            || (trav.clone(), ModeSelector::default()),
            |(trav, nav)| {
                trav.merge(black_box(&patch));
                nav.select(trav, &pose, &goal)
            },
            criterion::BatchSize::SmallInput,
        )
    });
    group.finish();
}

fn bench_mission(c: &mut Criterion) {
    let Some(reach) = scenario("reach") else {
        panic!("the reach scenario exists");
    };
    let options = MissionOptions::default();
    // The throughput is in simulated ticks: criterion's elements/s is ticks per second.
    let ticks = match run_mission_blocking(&reach, 1, &options) {
        Ok(outcome) => (outcome.sim_time / TICK).round() as u64,
        Err(e) => panic!("no runtime for the mission: {e}"),
    };
    let mut group = c.benchmark_group("mission");
    group.sample_size(10);
    group.throughput(Throughput::Elements(ticks));
    group.bench_function("reach_seed1", |b| {
        b.iter(|| run_mission_blocking(black_box(&reach), 1, &options))
    });
    group.finish();
}

criterion_group!(benches, bench_loops, bench_maps, bench_mission);
criterion_main!(benches);
