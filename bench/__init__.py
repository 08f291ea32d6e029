"""kinema's benchmarks: each measures kinema and its peer in the same run (see bench/README.md)."""
