"""The system a config describes, checked against its FMUs: modelDescriptions,
the variable graph, the Plan the master runs."""
