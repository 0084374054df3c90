# Sourced by setup.sh, lint.sh and test.sh: the Rust flags of this checkout's own builds.
# The default build (.cargo/config.toml) is portable, so a wheel made with `maturin build` runs on
# any x86-64 (the MLP kernel picks AVX-512 at run time). Builds made here, for this machine, use
# its full instruction set: about 9 % on the multibody solver (docs/sim-settings.md). The same
# flags in every script, so the release dependencies are built once. An empty
# CARGO_BUILD_RUSTFLAGS (set, but empty) builds portably here too.
export CARGO_BUILD_RUSTFLAGS="${CARGO_BUILD_RUSTFLAGS--C target-cpu=native}"
