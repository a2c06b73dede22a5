"""PureJaxRL's PPO on gymnax CartPole-v1, K seeds as one `jax.jit(jax.vmap(train))` call: the
on-policy anchor of benchmarks/onpolicy_seeds.py (issue 32).

This follows PureJaxRL's `ppo.py` (github.com/luchris429/purejaxrl, purejaxrl/ppo.py) and its
published CartPole config line by line: 4 envs x 128 steps, 4 epochs x 4 minibatches, lr 2.5e-4
annealed per update, clip 0.2 with value clipping, entropy 0.01, value coef 0.5, grad norm 0.5,
gamma 0.99, GAE lambda 0.95, tanh 64-64 actor and critic with orthogonal init (sqrt 2; 0.01 for
the actor's head, 1.0 for the critic's), Adam eps 1e-5, 500k env steps per seed. The networks are
written with jax.numpy instead of flax (the same layers and initialisers; one dependency fewer),
and log-probabilities of the categorical by hand instead of distrax. gymnax 1.x returns
`terminated` and `truncated`; PureJaxRL's `done` is their union, and GAE treats it as terminal.

Timed: the whole jitted call, compile included (a cold cache: this process compiles it once), then
outside the timed region a greedy evaluation of every member: `--eval-episodes` episodes of
gymnax's CartPole-v1 with argmax actions, counted solved at a return of 500.

    pip install "jax[cpu]==0.10.2" optax gymnax
    XLA_FLAGS=--xla_cpu_multi_thread_eigen=false taskset -c 1 python benchmarks/purejaxrl_ppo.py --seeds 16

Prints one JSON line: seeds, wall_s, training returns, greedy returns, solved counts, versions.
"""

from __future__ import annotations

import argparse
import json
import os
import time

# One thread for XLA, set before jax is imported (the benchmark compares one core with one core).
os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import optax  # noqa: E402

CONFIG = {"LR": 2.5e-4, "NUM_ENVS": 4, "NUM_STEPS": 128, "TOTAL_TIMESTEPS": 500_000, "UPDATE_EPOCHS": 4,
          "NUM_MINIBATCHES": 4, "GAMMA": 0.99, "GAE_LAMBDA": 0.95, "CLIP_EPS": 0.2, "ENT_COEF": 0.01,
          "VF_COEF": 0.5, "MAX_GRAD_NORM": 0.5, "ENV_NAME": "CartPole-v1", "ANNEAL_LR": True}


def dense(key, n_in: int, n_out: int, scale: float) -> dict:
    return {"w": jax.nn.initializers.orthogonal(scale)(key, (n_in, n_out)), "b": jnp.zeros(n_out)}


def init_network(key, obs_size: int, num_actions: int) -> dict:
    k = jax.random.split(key, 6)
    root2 = float(np.sqrt(2))
    return {"actor": [dense(k[0], obs_size, 64, root2), dense(k[1], 64, 64, root2),
                      dense(k[2], 64, num_actions, 0.01)],
            "critic": [dense(k[3], obs_size, 64, root2), dense(k[4], 64, 64, root2), dense(k[5], 64, 1, 1.0)]}


def mlp(layers: list[dict], x):
    for layer in layers[:-1]:
        x = jnp.tanh(x @ layer["w"] + layer["b"])
    return x @ layers[-1]["w"] + layers[-1]["b"]


def apply(params: dict, obs):
    """(logits, value), as PureJaxRL's ActorCritic."""
    return mlp(params["actor"], obs), mlp(params["critic"], obs)[..., 0]


def log_prob(logits, action):
    return jnp.take_along_axis(jax.nn.log_softmax(logits), action[..., None], axis=-1)[..., 0]


def entropy(logits):
    logp = jax.nn.log_softmax(logits)
    return -(jnp.exp(logp) * logp).sum(-1)


def make_train(config: dict):
    import gymnax
    from gymnax.wrappers.purerl import FlattenObservationWrapper, LogWrapper

    config = dict(config)
    config["NUM_UPDATES"] = config["TOTAL_TIMESTEPS"] // config["NUM_STEPS"] // config["NUM_ENVS"]
    config["MINIBATCH_SIZE"] = config["NUM_ENVS"] * config["NUM_STEPS"] // config["NUM_MINIBATCHES"]
    env, env_params = gymnax.make(config["ENV_NAME"])
    env = LogWrapper(FlattenObservationWrapper(env))
    obs_size = env.observation_space(env_params).shape[0]
    num_actions = env.action_space(env_params).n

    def linear_schedule(count):
        frac = 1.0 - (count // (config["NUM_MINIBATCHES"] * config["UPDATE_EPOCHS"])) / config["NUM_UPDATES"]
        return config["LR"] * frac

    tx = optax.chain(optax.clip_by_global_norm(config["MAX_GRAD_NORM"]),
                     optax.adam(learning_rate=linear_schedule if config["ANNEAL_LR"] else config["LR"], eps=1e-5))

    def train(rng):
        rng, init_key = jax.random.split(rng)
        params = init_network(init_key, obs_size, num_actions)
        opt_state = tx.init(params)
        rng, reset_key = jax.random.split(rng)
        obsv, env_state = jax.vmap(env.reset, in_axes=(0, None))(jax.random.split(reset_key, config["NUM_ENVS"]),
                                                                   env_params)

        def update_step(runner_state, _):
            def env_step(runner_state, _):
                params, opt_state, env_state, last_obs, rng = runner_state
                rng, action_key = jax.random.split(rng)
                logits, value = apply(params, last_obs)
                action = jax.random.categorical(action_key, logits)
                logp = log_prob(logits, action)
                rng, step_key = jax.random.split(rng)
                obsv, env_state, reward, terminated, truncated, info = jax.vmap(env.step, in_axes=(0, 0, 0, None))(
                    jax.random.split(step_key, config["NUM_ENVS"]), env_state, action, env_params)
                done = terminated | truncated  # PureJaxRL's `done` (gymnax < 1.0 returned it so): no bootstrap
                transition = (done, action, value, reward, logp, last_obs, info)
                return (params, opt_state, env_state, obsv, rng), transition

            runner_state, traj = jax.lax.scan(env_step, runner_state, None, config["NUM_STEPS"])
            params, opt_state, env_state, last_obs, rng = runner_state
            _, last_val = apply(params, last_obs)
            done, action, value, reward, logp, obs, info = traj

            def gae_step(carry, t):
                gae, next_value = carry
                d, v, r = t
                delta = r + config["GAMMA"] * next_value * (1 - d) - v
                gae = delta + config["GAMMA"] * config["GAE_LAMBDA"] * (1 - d) * gae
                return (gae, v), gae

            _, advantages = jax.lax.scan(gae_step, (jnp.zeros_like(last_val), last_val), (done, value, reward),
                                         reverse=True, unroll=16)
            targets = advantages + value

            def update_epoch(state, _):
                params, opt_state, rng = state

                def update_minibatch(state, batch):
                    params, opt_state = state
                    b_obs, b_action, b_value, b_logp, b_adv, b_target = batch

                    def loss_fn(params):
                        logits, v = apply(params, b_obs)
                        new_logp = log_prob(logits, b_action)
                        v_clipped = b_value + jnp.clip(v - b_value, -config["CLIP_EPS"], config["CLIP_EPS"])
                        value_loss = 0.5 * jnp.maximum(jnp.square(v - b_target),
                                                       jnp.square(v_clipped - b_target)).mean()
                        ratio = jnp.exp(new_logp - b_logp)
                        adv = (b_adv - b_adv.mean()) / (b_adv.std() + 1e-8)
                        actor_loss = -jnp.minimum(ratio * adv, jnp.clip(ratio, 1 - config["CLIP_EPS"],
                                                                        1 + config["CLIP_EPS"]) * adv).mean()
                        return actor_loss + config["VF_COEF"] * value_loss - config["ENT_COEF"] * entropy(logits).mean()

                    grads = jax.grad(loss_fn)(params)
                    updates, opt_state = tx.update(grads, opt_state)
                    return (optax.apply_updates(params, updates), opt_state), None

                rng, perm_key = jax.random.split(rng)
                batch_size = config["MINIBATCH_SIZE"] * config["NUM_MINIBATCHES"]
                perm = jax.random.permutation(perm_key, batch_size)
                batch = (obs, action, value, logp, advantages, targets)
                batch = jax.tree_util.tree_map(lambda x: x.reshape((batch_size,) + x.shape[2:]), batch)
                shuffled = jax.tree_util.tree_map(lambda x: jnp.take(x, perm, axis=0), batch)
                minibatches = jax.tree_util.tree_map(
                    lambda x: x.reshape((config["NUM_MINIBATCHES"], -1) + x.shape[1:]), shuffled)
                (params, opt_state), _ = jax.lax.scan(update_minibatch, (params, opt_state), minibatches)
                return (params, opt_state, rng), None

            (params, opt_state, rng), _ = jax.lax.scan(update_epoch, (params, opt_state, rng), None,
                                                       config["UPDATE_EPOCHS"])
            return (params, opt_state, env_state, last_obs, rng), info

        rng, train_key = jax.random.split(rng)
        runner_state = (params, opt_state, env_state, obsv, train_key)
        runner_state, metrics = jax.lax.scan(update_step, runner_state, None, config["NUM_UPDATES"])
        return {"params": runner_state[0], "metrics": metrics}

    return train, env, env_params


def greedy_returns(params: dict, env, env_params, seed: int, episodes: int, max_steps: int = 500):
    """Each member's argmax-action returns on `episodes` fresh episodes ([K, episodes])."""

    def episode(member_params, key):
        obs, state = env.reset(key, env_params)

        def step(carry, _):
            obs, state, key, total, alive = carry
            key, step_key = jax.random.split(key)
            logits, _ = apply(member_params, obs)
            obs, state, reward, terminated, truncated, _ = env.step(step_key, state, jnp.argmax(logits), env_params)
            done = terminated | truncated
            return (obs, state, key, total + reward * alive, alive * (1 - done)), None

        (_, _, _, total, _), _ = jax.lax.scan(step, (obs, state, key, 0.0, 1.0), None, max_steps)
        return total

    keys = jax.random.split(jax.random.PRNGKey(seed), episodes)
    per_member = jax.vmap(lambda p: jax.vmap(lambda k: episode(p, k))(keys))
    return np.asarray(jax.jit(per_member)(params))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=16, help="K: training runs vmapped in one call")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--total-timesteps", type=int, default=CONFIG["TOTAL_TIMESTEPS"])
    parser.add_argument("--eval-episodes", type=int, default=10)
    args = parser.parse_args()
    config = dict(CONFIG, TOTAL_TIMESTEPS=args.total_timesteps)

    start = time.perf_counter()
    train, env, env_params = make_train(config)
    rngs = jax.random.split(jax.random.PRNGKey(args.seed), args.seeds)
    out = jax.block_until_ready(jax.jit(jax.vmap(train))(rngs))
    wall = time.perf_counter() - start

    # PureJaxRL's own measure: the return of each env copy's most recently finished episode (LogWrapper's
    # returned_episode_returns) at the last step, averaged over the copies.
    training = np.asarray(out["metrics"]["returned_episode_returns"][:, -1, -1]).mean(-1).tolist()  # [K]
    greedy = greedy_returns(out["params"], env, env_params, args.seed + 10_000, args.eval_episodes)
    print(json.dumps({
        "side": "purejaxrl", "seeds": args.seeds, "total_timesteps": args.total_timesteps, "wall_s": round(wall, 2),
        "training_returns": [round(x, 1) for x in training],
        "training_solved": int(sum(x > 475 for x in training)),
        "greedy_returns": [round(float(x), 1) for x in greedy.mean(1)],
        "greedy_solved": int((greedy.min(1) >= 500).sum()),
        "versions": {"jax": jax.__version__, "optax": optax.__version__},
    }))


if __name__ == "__main__":
    main()
