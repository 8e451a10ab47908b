#!/usr/bin/env bash
# What the generated code adds to a clean debug build (issue 5, point 7; target 10 s).
#
# Builds three probe binaries in a scratch workspace next to a copy of the runtime, with
# the rover's dev profile (dependencies at opt-level 2, the probe at 0, no incremental
# cache, as in a clean `cargo build`), and times the rebuild of each probe alone:
#
#   loco         the generated module of a trivially small spec set (the locomotion
#                codegen case), instantiated: the baseline;
#   rover_plain  generated/rover.rs, nothing instantiated: its non-generic items only;
#   rover        generated/rover.rs with `agents(..)` called on concrete types (every
#                action trait through `Forwarded`, a Domain) and `dispatch` instantiated,
#                so every generic model function and recipe body is compiled, as in the
#                rover crate.
#
# The machine is shared: each probe is rebuilt RUNS times, interleaved, and the
# minimum is the figure (compiler/BENCHMARKS.md).
#
# Usage (from the repository root): compiler/benches/compile_time.sh [RUNS]
set -euo pipefail

runs=${1:-5}
root=$(pwd)
ws=$(mktemp -d -t roar-compile-time-XXXXXX)
trap 'rm -rf "$ws"' EXIT
mkdir -p "$ws/bt/src" "$ws/bt/gen" "$ws/runtime"
cp -r runtime/src runtime/Cargo.toml runtime/benches "$ws/runtime/"
cp Cargo.lock "$ws/"
{
    printf '[workspace]\nmembers = ["runtime", "bt"]\nresolver = "3"\n\n'
    sed -n '/^\[workspace.package\]/,/^# The root package/p' Cargo.toml | sed '$d'
    printf '[profile.dev.package."*"]\nopt-level = 2\n'
} > "$ws/Cargo.toml"
cat > "$ws/bt/Cargo.toml" <<'E'
[package]
name = "bt"
version = "0.1.0"
edition = "2024"
publish = false

[dependencies]
roar-runtime.workspace = true

[[bin]]
name = "loco"
path = "src/loco.rs"

[[bin]]
name = "rover_plain"
path = "src/rover_plain.rs"

[[bin]]
name = "rover"
path = "src/rover.rs"
E
cp generated/rover.rs "$ws/bt/gen/rover.rs"
cargo run -q -p roarc -- build compiler/tests/codegen/cases/locomotion.roar -o "$ws/bt/gen/loco.rs"

# One probe: the module, a Domain, and `agents(..)` over `Forwarded` actions.
probe() { # name module domain_impl forwarded_args
    cat > "$ws/bt/src/$1.rs" <<E
#[allow(dead_code)]
mod specs {
    include!("../gen/$2");
}

use roar_runtime::Value;
use roar_runtime::remote::{ActionCall, ActionFailure, ActionForwarder};

#[derive(Clone)]
struct Nowhere;

impl ActionForwarder for Nowhere {
    fn call(&self, _: ActionCall) -> impl Future<Output = Result<Value, ActionFailure>> + Send {
        std::future::ready(Err(ActionFailure::Transport("nowhere".into())))
    }
}

struct D;

$3

fn main() {
    let agents = specs::agents(specs::Implementations { domain: D,$4 });
    let call = ActionCall::new("a", "b", vec![]);
    let dispatched = specs::dispatch(&specs::Forwarded(Nowhere), call);
    println!("{} {}", agents.models.len(), std::mem::size_of_val(&dispatched));
}
E
}
# Every agent's actions are a field of `Implementations`, named after the agent.
fields=$(awk '/^pub struct Implementations</,/^}/' generated/rover.rs |
    sed -n 's/^    pub \([a-z0-9_]*\): .*/\1/p' | grep -v '^domain$')
forwarded=""
for field in $fields; do forwarded="$forwarded $field: specs::Forwarded(Nowhere),"; done
probe rover rover.rs 'impl specs::Domain for D {
    fn distance(&self, _: specs::Point, _: specs::Point) -> specs::Dist {
        specs::Dist::default()
    }
}' "$forwarded"
probe loco loco.rs 'impl specs::Domain for D {}' ""
cat > "$ws/bt/src/rover_plain.rs" <<'E'
#[allow(dead_code)]
mod specs {
    include!("../gen/rover.rs");
}

fn main() {
    println!("{}", std::mem::size_of::<specs::Agents>());
}
E

cd "$ws"
export CARGO_TARGET_DIR="$ws/target" CARGO_INCREMENTAL=0
cargo build -q --offline --bins
echo "generated lines: $(wc -l < bt/gen/loco.rs) (loco), $(wc -l < bt/gen/rover.rs) (rover)"
for _ in $(seq "$runs"); do
    for bin in loco rover_plain rover; do
        touch "bt/src/$bin.rs"
        start=$(date +%s.%N)
        cargo build -q --offline --bin "$bin"
        end=$(date +%s.%N)
        echo "$bin $(echo "$end - $start" | bc) s (load $(cut -d' ' -f1 /proc/loadavg))"
    done
done
cd "$root"
