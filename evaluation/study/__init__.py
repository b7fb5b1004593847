"""Studies: many independent tracking trials, aggregated with confidence intervals."""
