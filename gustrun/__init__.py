"""The experiment runner: YAML experiments, the ``gustwind`` CLI, MLflow tracking and the report."""
