# intomo — the two commands a new user needs are `make demo` and `make check`.
BUILD_DIR ?= build
SANITIZE_DIR ?= build-sanitize
JOBS ?= $(shell nproc 2>/dev/null || echo 2)
DEMO_INPUT ?= samples/three-accents.wav
DEMO_OUT ?= out
PREFIX ?= /usr/local
FUZZ_SECONDS ?= 60

.PHONY: all deps deps-check build demo check check-sanitize check-valgrind samples bench fuzz install blender-addon clean

all: build

# What the build and the demo need (scripts/install-deps --list demo names it).
deps:
	@bash scripts/install-deps demo

# What the tests need on top (scripts/install-deps --list check).
deps-check:
	@bash scripts/install-deps check

# deps first: the configure step needs src/outputs/preview's npm packages (three.js and
# esbuild, for the preview page) and stops with a message when they are missing.
$(BUILD_DIR)/CMakeCache.txt: | deps
	cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=RelWithDebInfo

build: deps $(BUILD_DIR)/CMakeCache.txt
	cmake --build $(BUILD_DIR) -j $(JOBS)

demo: build
	@mkdir -p $(DEMO_OUT)
	$(BUILD_DIR)/intomo fit $(DEMO_INPUT) -o $(DEMO_OUT)/demo.glb --csv $(DEMO_OUT)/demo.csv \
	  --plot $(DEMO_OUT)/demo.svg --report $(DEMO_OUT)/demo.json --html $(DEMO_OUT)/demo.html
	@echo
	@echo "The clip:    $(abspath $(DEMO_OUT)/demo.glb)  (open it in any glTF viewer or Blender)"
	@echo "The preview: $(abspath $(DEMO_OUT)/demo.html)  (open it in a web browser: the clip in 3-D with the voice and the speed plot)"
	@echo "The plot:    $(abspath $(DEMO_OUT)/demo.svg)  (open it in a web browser)"
	@echo "The motion:  $(abspath $(DEMO_OUT)/demo.csv), the report: $(abspath $(DEMO_OUT)/demo.json)"

check: deps-check
	@$(MAKE) --no-print-directory build
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS)

# The same tests under AddressSanitizer + UndefinedBehaviorSanitizer.
check-sanitize: deps-check
	cmake -S . -B $(SANITIZE_DIR) -DCMAKE_BUILD_TYPE=Debug -DINTOMO_SANITIZE=ON
	cmake --build $(SANITIZE_DIR) -j $(JOBS)
	cd $(SANITIZE_DIR) && ASAN_OPTIONS=detect_leaks=1:abort_on_error=0 \
	  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 ctest --output-on-failure -j $(JOBS)

# The end-to-end tests with every intomo run under valgrind memcheck: any
# memory error or leak fails them.
check-valgrind: deps-check
	@$(MAKE) --no-print-directory build
	INTOMO_REAL=$(abspath $(BUILD_DIR))/intomo bash tests/cli_test.sh tests/valgrind-intomo . $(BUILD_DIR)
	INTOMO_REAL=$(abspath $(BUILD_DIR))/intomo bash tests/bad_input_test.sh tests/valgrind-intomo \
	  $(BUILD_DIR)/tests/make_bad_inputs . $(BUILD_DIR)

# The libFuzzer harnesses (fuzz/), FUZZ_SECONDS each (default 60; the issue's
# soak is FUZZ_SECONDS=1800), two at a time; needs clang's libFuzzer runtime.
fuzz:
	@bash scripts/install-deps fuzz
	bash fuzz/run.sh $(FUZZ_SECONDS) 2

# Benchmarks (not tests); results and their commands are in docs/performance.md.
bench:
	@bash scripts/install-deps bench
	@$(MAKE) --no-print-directory build
	$(BUILD_DIR)/bench_page_faults 2000 5
	$(BUILD_DIR)/bench_fit_scaling 7
	bash bench/pipeline.sh $(BUILD_DIR) $(BUILD_DIR)/bench-out
	bash bench/record_latency.sh $(BUILD_DIR) $(BUILD_DIR)/bench-out/record 15

# Regenerates the sample voices (scripts/make-samples) and the gallery of their
# clips, plots and reports (scripts/make-gallery).
samples: deps-check
	@$(MAKE) --no-print-directory build
	bash scripts/make-samples $(abspath $(BUILD_DIR))/synth-voice
	bash scripts/make-gallery $(abspath $(BUILD_DIR))/intomo

# The library, headers, CLI, man page, pkg-config file and CMake package
# (DESTDIR=... stages it).
install: build
	cmake --install $(BUILD_DIR) --prefix $(PREFIX)

# The Blender add-on (blender/intomo_blender, docs/blender.md) as one zip that
# Preferences > Add-ons > Install takes. Needs only CMake (its tar writes the
# zip), not the build or the test tools.
blender-addon:
	@mkdir -p $(BUILD_DIR)
	@rm -f $(BUILD_DIR)/intomo-blender.zip.tmp
	cd blender && cmake -E tar cf $(abspath $(BUILD_DIR))/intomo-blender.zip.tmp --format=zip \
	  --mtime=2024-01-01 intomo_blender/*.py
	@mv $(BUILD_DIR)/intomo-blender.zip.tmp $(BUILD_DIR)/intomo-blender.zip
	@echo "The add-on: $(abspath $(BUILD_DIR))/intomo-blender.zip (docs/blender.md says how to install it)"

clean:
	rm -rf $(BUILD_DIR) $(SANITIZE_DIR) $(DEMO_OUT)
