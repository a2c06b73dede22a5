"""One module per algorithm; each exposes `make_agent(cfg, env, iterations, seeds=None, device="cpu") -> Agent`."""
