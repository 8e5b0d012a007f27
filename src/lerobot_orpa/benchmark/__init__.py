"""Table II of the ORPA paper as one run: config, cell evaluation through lerobot-eval, statistics, table, plot."""
