"""The one error type users see: where it happened, what is wrong, what to do."""


def _printable(text):
    """Control characters a user's file may hold (in a key, a value) are shown
    escaped, so that the message stays one paragraph on any terminal."""
    return "".join(c if c.isprintable() or c == " " else repr(c)[1:-1] for c in text)


class CosimError(Exception):
    """A problem in a config, an FMU or a run, reported without a traceback.

    where: "file.toml:12", "component 'plant' (AVSAPlant.fmu), variable 'theta'",
           "command line", ...
    what:  what is wrong, one sentence.
    hint:  what the user can do about it (optional).
    """

    def __init__(self, where, what, hint=None):
        self.where = where
        self.what = what
        self.hint = hint
        super().__init__(self.text())

    def text(self):
        msg = f"{self.where}: {self.what}" if self.where else self.what
        if self.hint:
            msg += f" ({self.hint})"
        return _printable(msg)


class StepError(CosimError):
    """An FMU returned Discard/Error/Fatal while the system was running."""

    def __init__(self, component, function, status, time, messages):
        self.component = component
        self.function = function
        self.status = status
        self.time = time
        self.messages = list(messages)
        from .execution.fmi import FmiStatus  # here: errors.py is imported by everything

        label = FmiStatus.label(status)
        logged = "; ".join(self.messages) if self.messages else "the FMU logged no message"
        super().__init__(
            f"component '{component}'",
            f"{function} returned {label} at t = {time:.6g} s: {logged}",
            "the results up to that time were written; check the FMU's inputs and parameters",
        )


class Terminated(StepError):
    """An FMU ended the simulation (FMI 3 terminateSimulation, FMI 2 Discard
    with fmi2Terminated) before completing its step: the run stops as
    'terminated' at the last complete point, not as a failure."""

    last_time = None  # the FMU's last successful time in the step, when it tells
