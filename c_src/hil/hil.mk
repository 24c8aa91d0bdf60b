# HIL: the proxy FMUs and hil-target programs (c_src/hil/README.md).
# Included by the top-level Makefile. The proxies go to fmus/hil/ (not fmus/):
# a proxy cannot initialize without its target running, so it must not be
# among the FMUs the generic FMI suites instantiate from fmus/*.fmu.

BUILD_HIL := $(PY) c_src/hil/build_hil.py
HIL_CONTROLLERS := $(patsubst %/model.toml,%,$(wildcard c_src/models/PIDScheduler/model.toml \
                                                        c_src/models/AdaptiveController/model.toml \
                                                        c_src/models/DualLoopController/model.toml))
# Plants behind a proxy: the master runs a controller against the real rig (or its
# firmware, c_src/hil/rig/); hil-target-<Plant> runs the plant's own model code.
HIL_PLANTS := $(patsubst %/model.toml,%,$(wildcard c_src/models/AVSAPlant/model.toml))
HIL_TEST_CONTROLLERS := tests/fixture_fmus/GlueProbe

.PHONY: hil hil-proxies hil-test hil-asan

hil: hil-proxies hil-test

# fmus/hil/<Controller>Proxy.fmu (+ fmi3/) and build/hil/hil-target-<Controller>
hil-proxies: $(STAMP)
ifneq ($(HIL_CONTROLLERS)$(HIL_PLANTS),)
	$(BUILD_HIL) $(HIL_CONTROLLERS) $(HIL_PLANTS) --out fmus/hil --target-dir build/hil \
	    --build-dir build/hil/gen $(if $(WERROR),--werror)
endif

# GlueProbe as a stand-in controller for the HIL tests, plain and with ASan + UBSan
hil-test: $(STAMP)
	$(BUILD_HIL) $(HIL_TEST_CONTROLLERS) --out build/hil/test-fmus --target-dir build/hil \
	    --build-dir build/hil/gen --werror

hil-asan: $(STAMP)
	$(BUILD_HIL) $(HIL_TEST_CONTROLLERS) $(HIL_CONTROLLERS) --out build/hil/asan-fmus \
	    --target-dir build/hil/asan --build-dir build/hil/asan-gen --sanitize

fmus: hil-proxies
test-fmus: hil-test
asan-fmus: hil-asan
