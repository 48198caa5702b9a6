# wxroute: the two commands a user needs are `make demo` and `make test`.
# Everything goes through CMake presets (CMakePresets.json); in CI (CI=true) warnings are errors.

PRESET ?= $(if $(CI),ci,release)
BUILD_DIR := build/$(PRESET)
JOBS ?= $(shell nproc 2>/dev/null || echo 2)

.PHONY: all setup configure build test demo bench format clean

all: build

setup:
	@bash scripts/setup.sh

configure: setup
	@cmake --preset $(PRESET) >/dev/null

build: configure
	@cmake --build $(BUILD_DIR) -j $(JOBS)

test: build
	@ctest --preset $(PRESET) -j $(JOBS)

demo: build
	@$(BUILD_DIR)/client/wxroute route --local --from -13.917,-171.750 --to -17.530,-149.830 \
	  --depart 1985-01-01T00:00Z --dn 10 --polar data/polars/boeck-v2.csv --weather synthetic:seed=1985

bench: build
	@bash bench/run_benchmarks.sh $(BUILD_DIR)

format:
	@git ls-files '*.h' '*.cc' | xargs clang-format -i

clean:
	@rm -rf build
