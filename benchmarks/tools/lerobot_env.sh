#!/usr/bin/env bash
# A separate virtual environment with stock LeRobot, to read the authority dataset and train LeRobot's
# own policies on it (benchmarks/tools/lerobot_roundtrip.py; docs/datasets.md, "Using the dataset
# with LeRobot").
#
#     bash benchmarks/tools/lerobot_env.sh [VENV]          # default .venv-lerobot
#     VENV/bin/python benchmarks/tools/lerobot_roundtrip.py DATASET --out result.json
#
# Why apart from the project's venv: lerobot 0.4.4 declares torch < 2.11, torchvision < 0.26,
# torchcodec < 0.11 and rerun-sdk < 0.27, and the project pins torch 2.14.1 / torchvision 0.29.1
# (the `network` extra) and rerun-sdk >= 0.28 (the `twin` extra), so pip cannot put both in one
# environment. Here lerobot is installed with --no-deps beside torch 2.14.1 and torchvision 0.29.1
# (the releases this workplace's disk holds: no multi-GB CUDA download; they run on the CPU) and the
# rest of lerobot's requirements within its own ranges; tested with these exact versions (a newer
# LeRobot may need others). What lerobot's reading and training do not import is left out:
# rerun-sdk (its viewer), wandb (logging, off), pynput (teleoperation), cmake (a build tool);
# pyserial (small, for its robots) is kept. pip's last step lists those overridden and missing requirements
# ("ERROR: pip's dependency resolver does not currently take into account ..."): expected, and it
# exits 0; the check at the end imports what the round trip uses.
#
# LeRobot decodes the videos with torchcodec, which loads the system's FFmpeg libraries (4 to 7);
# its other backend, "pyav", needs torchvision.io.VideoReader, gone from torchvision >= 0.26. On
# Debian 12: apt-get install libavutil57 libavcodec59 libavformat59 libavdevice59 libavfilter8
# libswscale6 libswresample4 (done here when they are missing and we are root with apt-get).
set -euo pipefail

VENV=${1:-.venv-lerobot}
PYTHON=${PYTHON:-python3.11}

LEROBOT=lerobot==0.4.4
TORCH=(torch==2.14.1 torchvision==0.29.1)
# lerobot 0.4.4's other requirements, at the versions this recipe was tested with (all inside its
# declared ranges but torchcodec, whose range is for torch < 2.11: 0.17.0 loads beside torch 2.14.1).
DEPS=(
  torchcodec==0.17.0
  datasets==4.8.5
  huggingface-hub==0.35.3
  diffusers==0.35.2
  accelerate==1.16.0
  draccus==0.10.0
  einops==0.8.2
  opencv-python-headless==4.12.0.88
  av==15.1.0
  jsonlines==4.0.0
  packaging==25.0
  pyserial==3.5
  gymnasium==1.4.0
  deepdiff==8.6.2
  'imageio[ffmpeg]==2.38.2'
  termcolor==3.4.0
  'setuptools>=71,<81'
)

if ! ldconfig -p | grep -qE 'libavutil\.so\.(56|57|58|59) '; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "installing FFmpeg's libraries for torchcodec (apt-get)" >&2
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      libavutil57 libavcodec59 libavformat59 libavdevice59 libavfilter8 libswscale6 libswresample4 >/dev/null
  else
    echo "warning: no FFmpeg libraries (libavutil.so.56-59) for torchcodec: LeRobot cannot decode the videos;" \
      "install them (Debian 12: libavutil57 libavcodec59 libavformat59 libavdevice59 libavfilter8 libswscale6 libswresample4)" >&2
  fi
fi

"$PYTHON" -m venv "$VENV"
PIP=("$VENV/bin/python" -m pip install -q)
"${PIP[@]}" "${TORCH[@]}"
"${PIP[@]}" --no-deps "$LEROBOT"
# torch and torchvision named again so that no requirement moves them
"${PIP[@]}" "${DEPS[@]}" "${TORCH[@]}"

"$VENV/bin/python" - <<'EOF'
from importlib.metadata import version

import lerobot.datasets.lerobot_dataset  # noqa: F401
import lerobot.policies.act.modeling_act  # noqa: F401

print("LeRobot environment ready:", ", ".join(
    f"{p} {version(p)}" for p in ("lerobot", "torch", "torchvision", "torchcodec", "datasets")
))
EOF
