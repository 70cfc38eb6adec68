#!/usr/bin/env bash
# The GPU check of a lent device machine, in one run of at most 10 minutes:
# installs the package (CUDA torch must already be there, as on the lent
# machine), times every network on CUDA beside the CPU, and checks that
# CUDA-trained models load and predict on the CPU. Usage (repository root):
#     bash benchmarks/gpu_check.sh [extra bench_gpu.py options]
set -euo pipefail
cd "$(dirname "$0")/.."
python -c "import torch" 2>/dev/null || pip install -q torch
pip install -q -e . >/dev/null
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader || true
timeout 540 python benchmarks/bench_gpu.py --require-cuda --n-windows 2000 \
  --epochs 2 --calls 100 "$@"
