"""One module per algorithm; each exposes `make_agent(cfg, env, total_updates) -> Agent`."""
