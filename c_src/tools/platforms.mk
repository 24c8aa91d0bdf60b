# platforms.mk - FMUs with the binaries of every platform (c_src/tools/platforms.py):
# x86_64 Linux (the host), x86_64 Windows (mingw-w64), aarch64 Linux (FMI 3 only),
# and macOS when zig (PyPI ziglang) is installed. A platform whose toolchain is
# missing is skipped with a message naming the package. `make fmus` stays host-only
# and keeps the cross binaries an earlier `make fmus-all` built.
.PHONY: fmus-all

fmus-all: $(STAMP)
	$(BUILD_FMU) $(MODELS) --out fmus --platforms all $(if $(WERROR),--werror)

# make test runs the cross-platform tests when the toolchains are there (.ci/apt/cross.txt)
test: WERROR := 1
test: fmus-all
