"""Layer 9, cli: ``cobot-casadi COMMAND`` (:mod:`.main`), one module per group of commands."""
