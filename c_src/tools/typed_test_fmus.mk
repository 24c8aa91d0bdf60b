# Hand-written FMI 2/3 test FMUs for the master's type, array and termination
# tests (tests/fixture_fmus/typed/*: model.c + modelDescription.xml): fmugen
# makes only Float64/Int32/Boolean/String/Enumeration variables. Built into
# build/test-fmus/typed/: the glue's own tests take every FMU of build/test-fmus/.
TYPED_FMU_DIRS := $(wildcard tests/fixture_fmus/typed/*/modelDescription.xml)
TYPED_FMUS := $(patsubst tests/fixture_fmus/typed/%/modelDescription.xml,build/test-fmus/typed/%.fmu,$(TYPED_FMU_DIRS))

build/test-fmus/typed/%.fmu: tests/fixture_fmus/typed/%/model.c tests/fixture_fmus/typed/%/modelDescription.xml tests/fixture_fmus/typed/build_typed_fmu.py $(STAMP)
	$(PY) tests/fixture_fmus/typed/build_typed_fmu.py tests/fixture_fmus/typed/$* $@

test-fmus: $(TYPED_FMUS)
