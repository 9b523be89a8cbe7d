# The image every gustwind pod runs (Ray head, Ray workers, the job submitter, MLflow server).
# Build from the repository root:
#   docker build -f k8s/Dockerfile -t gustwind:0.1.0 .
# torch comes from PyPI by default (a CUDA-enabled wheel, so the same image serves the GPU
# worker group). For a smaller CPU-only image pass the PyTorch CPU wheel index:
#   docker build -f k8s/Dockerfile --build-arg TORCH_INDEX_URL=<cpu wheel index> -t gustwind:0.1.0 .
FROM python:3.11-slim-bookworm

# wget: KubeRay's readiness/liveness probes call it; procps: `ps` for debugging Ray workers.
RUN apt-get update \
 && apt-get install -y --no-install-recommends wget procps \
 && rm -rf /var/lib/apt/lists/*

# Non-root: the manifests run every container as uid/gid 1000 (runAsNonRoot).
RUN groupadd --gid 1000 ray \
 && useradd --uid 1000 --gid 1000 --create-home --shell /bin/bash ray

WORKDIR /home/ray/gustwind

ARG TORCH_INDEX_URL=""
# Same pin as the development venv (pyproject allows <2.14).
RUN pip install --no-cache-dir ${TORCH_INDEX_URL:+--index-url "$TORCH_INDEX_URL"} "torch==2.13.0"

# Dependencies change less often than code: install them from pyproject.toml first so a code
# edit does not re-download Ray.
COPY pyproject.toml README.md ./
COPY gustwind/ gustwind/
COPY algos/ algos/
COPY gustrun/ gustrun/
RUN pip install --no-cache-dir . \
 && python -c "import gustwind, algos, gustrun, ray; assert ray.__version__.startswith('2.60')"

# The experiment YAMLs the RayJob entrypoint names by relative path (k8s/rayjob.yaml).
COPY experiments/ experiments/
RUN chown -R 1000:1000 /home/ray

USER 1000:1000
ENV PYTHONUNBUFFERED=1 \
    HOME=/home/ray
CMD ["bash"]
