"""Corrective datasets: read demos, perturb their execution, write episodes with feedback labels."""
