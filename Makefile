# ecml: the two commands of the README.
#   make demo   install what is missing, build (Release), run the main job on the bundled scene
#   make test   install what is missing, build, run the whole test suite
#   make test-sanitize(-core)   the suite (or the io/geo/core tests) under ASan + UBSan; make fuzz
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?= -DCMAKE_BUILD_TYPE=Release

SANITIZE_DIR ?= build-sanitize
SANITIZE_FLAGS ?= -DCMAKE_BUILD_TYPE=RelWithDebInfo -DECML_SANITIZE=ON

.PHONY: all setup build install demo test test-sanitize test-sanitize-core fuzz bench clean

all: build

setup:
	@scripts/setup.sh

$(BUILD_DIR)/CMakeCache.txt:
	cmake -S . -B $(BUILD_DIR) $(CMAKE_FLAGS)

build: setup $(BUILD_DIR)/CMakeCache.txt
	cmake --build $(BUILD_DIR) -j $(JOBS)

# The CLI, the shipped models and the Python module under PREFIX (CMAKE_INSTALL_PREFIX, /usr/local).
install: build
	cmake --install $(BUILD_DIR)

demo: build
	@scripts/demo.sh $(BUILD_DIR)

test: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS)

# The whole suite under ASan + UBSan in a second build folder (slow: about twice the build).
test-sanitize: setup
	cmake -S . -B $(SANITIZE_DIR) $(SANITIZE_FLAGS)
	cmake --build $(SANITIZE_DIR) -j $(JOBS)
	cd $(SANITIZE_DIR) && ctest --output-on-failure -j $(JOBS)

# Only the readers, maps and core under the sanitizers (what CI always runs).
test-sanitize-core: setup
	cmake -S . -B $(SANITIZE_DIR) $(SANITIZE_FLAGS)
	cmake --build $(SANITIZE_DIR) -j $(JOBS) --target ecml_core_tests ecml_io_tests ecml_geo_tests
	for t in core io geo; do $(SANITIZE_DIR)/tests/ecml_$${t}_tests || exit 1; done

# Every reader under libFuzzer for SECONDS each (default 45).
fuzz: build
	scripts/fuzz.sh $(SECONDS)

bench: build
	@for b in $(BUILD_DIR)/bench/ecml_bench_*; do [ -x $$b ] && $$b; done

clean:
	rm -rf $(BUILD_DIR)
