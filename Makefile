# Quick start on a fresh Debian 12 machine:  make demo   and   make test
# Everything builds into build/ (binaries in build/bin/); the demo writes out/cornell_box/.

SHELL := /bin/bash
BUILD ?= build
ASAN_BUILD ?= build-asan
FUZZ_BUILD ?= build-fuzz
FUZZ_SECONDS ?= 20
FUZZ_TARGETS := fuzz_obj fuzz_gltf fuzz_job_spec fuzz_texture fuzz_task
JOBS ?= $(shell nproc)

# Debian packages the build and tests need (installed with --no-install-recommends); python3,
# openssl, curl and procps are for the test scripts (JSON checks, test certificates, /metrics,
# pgrep); llvm-14 for llvm-symbolizer (the sanitizers' stacks, which fuzz/lsan.supp matches
# by function name). Checked from a bare Debian 12 root (debootstrap --variant=minbase) plus
# make and git.
DEPS := cmake ninja-build g++ pkg-config git \
  libgrpc++-dev protobuf-compiler-grpc libssl-dev libsqlite3-dev libprotobuf-dev protobuf-compiler libabsl-dev \
  libopenimageio-dev openimageio-tools libspdlog-dev libglm-dev nlohmann-json3-dev \
  libtinyobjloader-dev libtinygltf-dev libcli11-dev libmeshoptimizer-dev \
  libegl-dev libgl-dev libopengl-dev libegl-mesa0 libgl1-mesa-dri \
  libgtest-dev libgmock-dev libembree-dev libtbb-dev \
  libcpp-httplib-dev nodejs chromium zlib1g-dev clang libclang-rt-14-dev \
  python3 openssl curl procps llvm-14

# rad-bench's plot labels use DejaVu Sans.
BENCH_DEPS := fonts-dejavu-core

# Containers (deploy/): podman with runc, netavark + aardvark-dns (service names resolve in a
# compose network) and iptables (netavark's firewall driver; without it the first image build
# fails with "netavark: No such file or directory"), debootstrap for the base image,
# podman-compose; curl for /metrics.
DEPLOY_DEPS := podman runc fuse-overlayfs slirp4netns uidmap netavark aardvark-dns iptables \
  debootstrap podman-compose curl

.PHONY: deps web-deps bench-deps deploy-deps build test demo bench format clean asan fuzz images deploy-smoke k8s-check

deps bench-deps deploy-deps: PKGS = $(if $(filter bench-deps,$@),$(BENCH_DEPS),$(if $(filter deploy-deps,$@),$(DEPLOY_DEPS),$(DEPS)))
deps bench-deps deploy-deps:
	@missing=$$(for p in $(PKGS); do dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q "install ok installed" || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing: $$missing"; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends $$missing; \
	else echo "deps: all present"; fi
	@if [ "$@" = deps ]; then $(MAKE) --no-print-directory web-deps; fi

# The web UI's npm packages (three.js, esbuild; playwright-core for the browser test), exactly
# as web/package-lock.json pins them. Debian's nodejs has no npm: the npm package brings it.
web-deps:
	@command -v npm >/dev/null || { SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends npm; }
	@if [ ! -f web/node_modules/.package-lock.json ] || [ web/package-lock.json -nt web/node_modules/.package-lock.json ]; then \
	  echo "npm ci in web/"; cd web && npm ci --no-audit --no-fund --loglevel=error; \
	else echo "web-deps: all present"; fi

$(BUILD)/build.ninja:
	cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo

build: deps $(BUILD)/build.ninja
	cmake --build $(BUILD) -j $(JOBS)

# Core, tracer and service unit tests again under AddressSanitizer + UndefinedBehaviorSanitizer (no GL,
# so no Mesa leak suppressions are needed; the GL tests are not built with sanitizers).
asan: deps
	@[ -f $(ASAN_BUILD)/build.ninja ] || cmake -S . -B $(ASAN_BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Debug -DRAD_SANITIZE=ON
	cmake --build $(ASAN_BUILD) -j $(JOBS) --target core_tests trace_tests service_tests gather_lod_test gather_cull_test
	ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 $(ASAN_BUILD)/bin/core_tests
	ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 $(ASAN_BUILD)/bin/trace_tests
	ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 $(ASAN_BUILD)/bin/service_tests
	ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 $(ASAN_BUILD)/bin/gather_lod_test
	ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 $(ASAN_BUILD)/bin/gather_cull_test

test: build asan fuzz
	cd $(BUILD) && ctest --output-on-failure -j 2 --timeout 1200

# The libFuzzer targets (fuzz/, clang, ASan/UBSan) built in $(FUZZ_BUILD) and run
# FUZZ_SECONDS each (20 in make test; `make fuzz FUZZ_SECONDS=600` for the long runs) on their
# corpora; any crash, leak, timeout or out-of-memory fails, leaving the input in
# $(FUZZ_BUILD)/artifacts/.
fuzz: deps
	@[ -f $(FUZZ_BUILD)/build.ninja ] || cmake -S . -B $(FUZZ_BUILD) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	  -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DRAD_FUZZ=ON
	cmake --build $(FUZZ_BUILD) -j $(JOBS) --target $(FUZZ_TARGETS)
	fuzz/run.sh $(FUZZ_BUILD) $(FUZZ_SECONDS) $(FUZZ_TARGETS)

# `make demo HTTP=127.0.0.1:8080` also serves the web UI: open the URL it prints to watch the
# bake pass by pass (it keeps serving after the render until Ctrl-C).
demo: build
	@mkdir -p out/cornell_box
	$(BUILD)/bin/rad render scenes/cornell_box/cornell_box.obj --spec scenes/cornell_box/demo_spec.json --out out/cornell_box$(if $(HTTP), --http $(HTTP))
	@echo "demo: image in out/cornell_box/image.png (image.exr, lightmaps/, scene.gltf, report.json beside it)"

bench: build bench-deps
	@mkdir -p out/bench
	$(BUILD)/bin/rad-bench bake --out out/bench
	$(BUILD)/bin/rad-bench trace --out out/bench
	$(BUILD)/bin/rad-bench trace-vs-embree --out out/bench
	$(BUILD)/bin/rad-bench dispatch --out out/bench
	$(BUILD)/bin/rad-bench scale --out out/bench

# Container images of rad-server, rad-baker, rad-tracer (podman; Debian base by debootstrap).
images: build deploy-deps
	deploy/images.sh

# The compose stack end to end: images, a Cornell box job through the containers, teardown
# (about 1 minute with the base image made, 3 the first time). Not part of `make test`.
deploy-smoke: build deploy-deps
	deploy/smoke.sh

# The Kubernetes manifests rendered and validated offline (also part of `make test`).
k8s-check: build
	tests/k8s_test.sh $(BUILD)/bin .

format:
	clang-format -i $$(git ls-files '*.h' '*.cc')

clean:
	rm -rf $(BUILD) $(ASAN_BUILD) $(FUZZ_BUILD) out
