"""Run an SSP archive in libcosim (libcosimpy) and print every Real output of every
component after each step, as JSON lines: {"t": ..., "values": {"comp.var": ...}}.

    python libcosim_run.py SYSTEM.ssp STEPS

Started by the tests in a subprocess: libcosim aborts the whole process when an
FMU reports an error, which must not take the test session with it."""
import json
import sys


def main(ssp, steps):
    from libcosimpy.CosimEnums import CosimVariableCausality, CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_ssp_file(ssp_path=ssp)
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer=observer)
    outputs = []  # (slave index, instance name, [(name, vr)])
    for info in ex.slave_infos():
        name = info.name.decode()
        real_outputs = [(v.name.decode(), v.reference) for v in ex.slave_variables(info.index)
                        if v.type == CosimVariableType.REAL.value and v.causality == CosimVariableCausality.OUTPUT.value]
        outputs.append((info.index, name, real_outputs))

    def sample(t):
        values = {}
        for index, name, outs in outputs:
            got = observer.last_real_values(slave_index=index, variable_references=[vr for _, vr in outs])
            values.update({f"{name}.{var}": float(x) for (var, _), x in zip(outs, got)})
        print(json.dumps({"t": t, "values": values}), flush=True)

    for k in range(steps + 1):
        if k > 0:
            if not ex.step():
                print(json.dumps({"error": f"step {k} failed"}), flush=True)
                return 1
        sample(ex.status().current_time * 1e-9)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], int(sys.argv[2])))
