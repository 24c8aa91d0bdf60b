# The master's compiled step loop (c_src/steploop/README.md): a plain C shared
# library the master loads with ctypes, and its checksum, which the master
# checks before loading it (a damaged file is refused, never run).

STEPLOOP := build/steploop/libsteploop.so
STEPLOOP_CFLAGS := -std=c11 -O2 -ffp-contract=off -fPIC -shared -fvisibility=hidden -Wall -Wextra -Wpedantic

.PHONY: steploop
steploop: $(STEPLOOP)

$(STEPLOOP): c_src/steploop/steploop.c c_src/steploop/steploop.mk
	@mkdir -p $(@D)
	$(CC) $(STEPLOOP_CFLAGS) $(if $(WERROR),-Werror) -o $@.tmp $< -lm
	cd $(@D) && sha256sum $(@F).tmp | sed 's/\.tmp$$//' > $(@F).sha256.tmp
	mv $@.tmp $@ && mv $@.sha256.tmp $@.sha256

fmus: steploop
