# Fuzz drivers (c_src/fuzz/README.md), included by the top-level Makefile.
# build/fuzz/fmi_fuzz drives any FMU binary through dlopen; the -asan build
# loads the FMUs of `make asan-fmus` (an ASan binary needs an ASan program).

FUZZ_DIR := build/fuzz
FUZZ_CC ?= cc
FUZZ_CFLAGS := -std=c99 -O2 -ffp-contract=off -Wall -Wextra -Ic_src/fmi/fmi2 -Ic_src/fmi/fmi3
FUZZ_SAN := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -g -O1
FMI_FUZZ_SRC := c_src/fuzz/fmi_fuzz.c c_src/fuzz/fmi_api.c
FMI_FUZZ_DEPS := $(FMI_FUZZ_SRC) c_src/fuzz/fmi_api.h

.PHONY: fuzz-drivers

fuzz-drivers: $(FUZZ_DIR)/fmi_fuzz $(FUZZ_DIR)/fmi_fuzz-asan

$(FUZZ_DIR)/fmi_fuzz: $(FMI_FUZZ_DEPS)
	@mkdir -p $(FUZZ_DIR)
	$(FUZZ_CC) $(FUZZ_CFLAGS) $(FMI_FUZZ_SRC) -o $@ -ldl -lm

$(FUZZ_DIR)/fmi_fuzz-asan: $(FMI_FUZZ_DEPS)
	@mkdir -p $(FUZZ_DIR)
	$(FUZZ_CC) $(FUZZ_CFLAGS) $(FUZZ_SAN) $(FMI_FUZZ_SRC) -o $@ -ldl -lm

test-fmus: fuzz-drivers

# What `make fuzz` runs, and at which scale.
FUZZ_TESTS := tests/test_fmi_fuzz_c.py tests/test_hil_fuzz.py tests/test_fmi_fuzz.py \
              tests/test_sanitizer.py tests/test_fuzz_regressions.py tests/test_config_fuzz.py \
              tests/test_sweep_fuzz.py
FUZZ_ENV := VSA_FUZZ_C_SEQUENCES=100000 VSA_HIL_FUZZ_FRAMES=1000000 VSA_FUZZ_SEQUENCES=2000 \
            VSA_CONFIG_EXAMPLES=10000

# The hil-target's frame handling (hil_target.c, included) with GlueProbe as
# the controller, plain and with ASan + UBSan; needs `make hil-test` first.
HIL_FUZZ_CTRL := tests/fixture_fmus/GlueProbe
HIL_FUZZ_GEN := build/hil/gen/GlueProbe/gen
HIL_FUZZ_INC := -I$(HIL_FUZZ_GEN) -Ic_src/glue -Ic_src/hil -Ic_src/hil/target -I$(HIL_FUZZ_CTRL) \
                -Ic_src/fuzz -Ic_src/hil/blake2 -DHIL_DEFAULT_RESOURCES='""'
HIL_MAC_SRC := c_src/hil/mac.c c_src/hil/blake2/blake2s-ref.c
HIL_FUZZ_SRC := c_src/fuzz/hil_fuzz_target.c c_src/fuzz/wire_model.c c_src/hil/target/target_glue.c \
                c_src/hil/protocol.c c_src/hil/compact.c c_src/hil/link.c c_src/hil/iface.c \
                c_src/glue/fmu_vartable.c \
                c_src/hil/keyfile.c $(HIL_MAC_SRC) \
                $(HIL_FUZZ_CTRL)/model.c $(HIL_FUZZ_GEN)/fmu_vars.c
HIL_FUZZ_DEPS := $(HIL_FUZZ_SRC) c_src/fuzz/hil_fuzz_target_v2.c \
                 $(wildcard c_src/fuzz/*.h c_src/hil/*.h c_src/hil/target/*.[ch])

fuzz-drivers: $(FUZZ_DIR)/hil_fuzz_target $(FUZZ_DIR)/hil_fuzz_target-asan

# GlueProbe's generated variable table comes from `make hil-test` (a clean clone has none yet).
$(HIL_FUZZ_GEN)/fmu_vars.c: | hil-test
	@true

$(FUZZ_DIR)/hil_fuzz_target: $(HIL_FUZZ_DEPS) | hil-test
	@mkdir -p $(FUZZ_DIR)
	$(FUZZ_CC) -std=c99 -O2 -Wall -Wextra $(HIL_FUZZ_INC) $(HIL_FUZZ_SRC) -o $@ -lm

$(FUZZ_DIR)/hil_fuzz_target-asan: $(HIL_FUZZ_DEPS) | hil-test
	@mkdir -p $(FUZZ_DIR)
	$(FUZZ_CC) -std=c99 -Wall -Wextra $(FUZZ_SAN) $(HIL_FUZZ_INC) $(HIL_FUZZ_SRC) -o $@ -lm

# A proxy FMU (any, dlopen) against GlueProbe's real target behind a lying relay.
HIL_PROXY_FUZZ_SRC := c_src/fuzz/hil_fuzz_proxy.c c_src/fuzz/fmi_api.c $(filter-out c_src/fuzz/hil_fuzz_target.c,$(HIL_FUZZ_SRC))

fuzz-drivers: $(FUZZ_DIR)/hil_fuzz_proxy $(FUZZ_DIR)/hil_fuzz_proxy-asan

$(FUZZ_DIR)/hil_fuzz_proxy: $(HIL_FUZZ_DEPS) c_src/fuzz/hil_fuzz_proxy.c | hil-test
	@mkdir -p $(FUZZ_DIR)
	$(FUZZ_CC) -std=c99 -O2 -Wall -Wextra -pthread $(HIL_FUZZ_INC) -Ic_src/fmi/fmi2 -Ic_src/fmi/fmi3 \
	    $(HIL_PROXY_FUZZ_SRC) -o $@ -ldl -lm

$(FUZZ_DIR)/hil_fuzz_proxy-asan: $(HIL_FUZZ_DEPS) c_src/fuzz/hil_fuzz_proxy.c | hil-test
	@mkdir -p $(FUZZ_DIR)
	$(FUZZ_CC) -std=c99 -Wall -Wextra -pthread $(FUZZ_SAN) $(HIL_FUZZ_INC) -Ic_src/fmi/fmi2 \
	    -Ic_src/fmi/fmi3 $(HIL_PROXY_FUZZ_SRC) -o $@ -ldl -lm

# The decoders against wire_model.c: a standalone deterministic run (any cc),
# and the same target under libFuzzer when clang is there (.ci/apt/fuzz.txt).
HIL_DECODE_SRC := c_src/fuzz/hil_decode_fuzz.c c_src/fuzz/wire_model.c c_src/hil/protocol.c \
                  c_src/hil/compact.c $(HIL_MAC_SRC)
HIL_DECODE_DEPS := $(HIL_DECODE_SRC) c_src/fuzz/wire_model.h c_src/hil/protocol.h \
                   c_src/hil/frame_bytes.h
FUZZ_CLANG ?= clang

fuzz-drivers: $(FUZZ_DIR)/hil_decode_fuzz

$(FUZZ_DIR)/hil_decode_fuzz: $(HIL_DECODE_DEPS)
	@mkdir -p $(FUZZ_DIR)
	$(FUZZ_CC) -std=c99 -Wall -Wextra -DSTANDALONE $(FUZZ_SAN) -Ic_src/hil -Ic_src/fuzz -Ic_src/hil/blake2 \
	    $(HIL_DECODE_SRC) -o $@ -lm

$(FUZZ_DIR)/hil_decode_libfuzzer: $(HIL_DECODE_DEPS)
	@mkdir -p $(FUZZ_DIR)
	$(FUZZ_CLANG) -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
	    -Ic_src/hil -Ic_src/fuzz -Ic_src/hil/blake2 $(HIL_DECODE_SRC) -o $@ -lm
