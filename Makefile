# The README's two commands: `make run` (the main job) and `make test` (the whole suite).
.PHONY: run test lint bench

run:
	cargo run --release -p radar_core --example simulate

test: lint
	cargo test --workspace

lint:
	cargo fmt --all -- --check
	cargo clippy --workspace --all-targets -- -D warnings

bench:
	cargo bench -p radar_core --bench radar
