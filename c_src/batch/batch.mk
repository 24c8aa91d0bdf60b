# batch.mk - the tuning's shared library (include from the top-level Makefile:
#   include c_src/batch/batch.mk
# ). `python -m orchestration.studies.tuning` builds the same library itself when it is
# missing or older than its sources, with the same command.
BATCH_SRC := c_src/batch/pid_batch.c c_src/common/pid_sched.c c_src/common/pid23.c \
             c_src/common/gain_table.c c_src/common/avsa_map.c c_src/common/avsa_schedule.c \
             c_src/common/hammerstein.c c_src/common/ref_filter.c
BATCH_LIB := build/batch/libpidbatch.so

$(BATCH_LIB): $(BATCH_SRC) $(wildcard c_src/common/*.h) c_src/batch/pid_batch.h
	@mkdir -p $(dir $@)
	$(CC) -std=c99 -O2 -fPIC -shared -Wall -Wextra -Wpedantic -Werror \
	  -Ic_src/common -Ic_src/batch $(BATCH_SRC) -o $@ -lm
