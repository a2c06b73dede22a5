"""The Atari family moved to rlpipe/envs/atari.py; this path keeps its names and
`python -m rlpipe.atari` (the games env.game takes)."""

from rlpipe.envs.atari import *  # noqa: F403
from rlpipe.envs.atari import __doc__ as _doc  # noqa: F401
from rlpipe.envs.atari import games

if __name__ == "__main__":
    print("\n".join(games()))
