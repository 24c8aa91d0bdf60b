# `make format`: the C style of .clang-format over the project's own C sources
# (not the official FMI headers). Needs clang-format (Debian package clang-format).
FORMAT_SOURCES = $(filter-out c_src/fmi/%,$(shell git ls-files 'c_src/*.c' 'c_src/*.h' 'tests/*.c' 'tests/*.h'))

.PHONY: format
format:
	@command -v clang-format >/dev/null || { echo "make format needs clang-format (apt-get install clang-format)"; exit 2; }
	clang-format -i --style=file $(FORMAT_SOURCES)
