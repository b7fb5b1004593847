"""TIP, experiments, Table 2, Rerun recordings and the ``robotenis`` command line."""
