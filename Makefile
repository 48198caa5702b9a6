# wxroute: the two commands a user needs are `make demo` and `make test`.
# Everything goes through CMake presets (CMakePresets.json); in CI (CI=true) warnings are errors.

PRESET ?= $(if $(CI),ci,release)
BUILD_DIR := build/$(PRESET)
JOBS ?= $(shell nproc 2>/dev/null || echo 2)

FUZZ_SECONDS ?= 30

# Compiled through ccache when it is installed (scripts/setup.sh installs it): rebuilds, and the
# image's build stage in tests/deploy/podman_compose_test.sh (make build's commands, in this
# tree's path), hit the cache. CMake takes the launchers from the environment when it first
# configures a build directory.
ifneq ($(shell command -v ccache 2>/dev/null),)
export CMAKE_C_COMPILER_LAUNCHER ?= ccache
export CMAKE_CXX_COMPILER_LAUNCHER ?= ccache
export CCACHE_BASEDIR ?= $(CURDIR)
export CCACHE_NOHASHDIR ?= 1
endif

.PHONY: all setup configure build test test-quick test-podman demo demo-forecast bench fuzz format clean web

all: build

setup:
	@bash scripts/setup.sh

configure: setup
	@cmake --preset $(PRESET) >/dev/null

build: configure web
	@cmake --build $(BUILD_DIR) -j $(JOBS)

# The web front end (client/web): node modules from the lockfile (npm ci, again only when the
# lockfile changes), then the Vite build into client/web/dist/, which wxroute-server serves at /.
WEB_DIR := client/web
WEB_SOURCES := $(wildcard $(WEB_DIR)/src/*) $(WEB_DIR)/index.html $(WEB_DIR)/vite.config.ts $(WEB_DIR)/tsconfig.json
web: setup $(WEB_DIR)/dist/index.html

$(WEB_DIR)/node_modules/.package-lock.json: $(WEB_DIR)/package-lock.json $(WEB_DIR)/package.json
	@cd $(WEB_DIR) && npm ci --no-audit --no-fund --loglevel=error
	@touch $@

$(WEB_DIR)/dist/index.html: $(WEB_DIR)/node_modules/.package-lock.json $(WEB_SOURCES)
	@cd $(WEB_DIR) && npm run --silent build -- --logLevel warn

test: build
	@ctest --preset $(PRESET) -j $(JOBS)

# The deployment built and run for real with podman (root; deploy/README.md) on its own, after
# make build (whose compiler cache the image's build stage reuses).
test-podman: build
	@tests/deploy/podman_compose_test.sh $(PRESET)

# The unit tests alone (CTest label unit: no servers, browser or nginx; no web build needed).
# The other labels: integration, browser, deploy (ctest --preset $(PRESET) -L LABEL).
test-quick: configure
	@cmake --build $(BUILD_DIR) -j $(JOBS)
	@ctest --preset $(PRESET) -L unit -j $(JOBS)

# The main job on the embedded data, through the real server: Moorea -> Hiva Oa on ERA-Interim
# July 2000, Boeck canoe, land avoided (GSHHG i), with its error bar; writes route.geojson and
# route.gpx.
demo: build
	@bash scripts/demo.sh $(BUILD_DIR)

# The second demo, on a real forecast: Beaufort (North Carolina) -> Bermuda, leaving
# 2017-09-06T18Z on the embedded GFS 1 degree forecast (gfs-2017-09-06-caribbean, 0-144 h), a
# First 40, land avoided, with its error bar; writes forecast_route.geojson and forecast_route.gpx.
demo-forecast: build
	@bash scripts/demo_forecast.sh $(BUILD_DIR)

bench: build
	@bash bench/run_benchmarks.sh $(BUILD_DIR)

# libFuzzer: the polar parser, the manifest loader and the server's request path (route and
# study JSON -> proto -> checks -> planned work), FUZZ_SECONDS each (REQUEST_FUZZ_SECONDS for the
# request path), seeded with the real files and the reproducers in tests/fuzz/corpus/.
REQUEST_FUZZ_SECONDS ?= $(FUZZ_SECONDS)
fuzz: setup
	@cmake -S . -B build/fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ \
	  -DWXROUTE_FUZZ=ON -DWXROUTE_BUILD_TESTS=OFF -DWXROUTE_BUILD_BENCH=OFF >/dev/null
	@cmake --build build/fuzz -j $(JOBS) --target polar_parser_fuzzer manifest_fuzzer request_fuzzer
	@mkdir -p build/fuzz/corpus/polar build/fuzz/corpus/manifest build/fuzz/corpus/request
	@cp -f data/polars/*.csv tests/data/polars/* build/fuzz/corpus/polar/ 2>/dev/null || true
	@cp -f data/weather/*.json build/fuzz/corpus/manifest/
	@cp -f tests/fuzz/corpus/request/*.json build/fuzz/corpus/request/
	build/fuzz/tests/fuzz/polar_parser_fuzzer -max_total_time=$(FUZZ_SECONDS) -max_len=4096 build/fuzz/corpus/polar
	build/fuzz/tests/fuzz/manifest_fuzzer -max_total_time=$(FUZZ_SECONDS) -max_len=4096 build/fuzz/corpus/manifest
	build/fuzz/tests/fuzz/request_fuzzer -max_total_time=$(REQUEST_FUZZ_SECONDS) -max_len=4096 -rss_limit_mb=2048 \
	  -timeout=10 build/fuzz/corpus/request

format:
	@git ls-files '*.h' '*.cc' | xargs clang-format -i

clean:
	@rm -rf build
