"""Running a Plan: FMU instances and their prepared FMI calls, the master's
stepping, real-time pacing."""
