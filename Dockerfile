# anycost: API server, dashboard, trainer and job worker in one image (docker-compose.yml runs it).
#
#   docker build -t anycost .                               # CPU torch (the default)
#   docker build -t anycost --build-arg TORCH_VARIANT=cu128 .   # CUDA 12.8 torch
#
# TORCH_VARIANT names a PyTorch wheel index (cpu, cu126, cu128, …). The lock file pins the CPU
# wheel from the developers' local wheel folder, which an image build cannot see, so torch is
# installed from PyTorch's own index and everything else exactly as uv.lock pins it.

FROM node:22-slim AS dashboard
WORKDIR /src/frontend
COPY frontend/package.json frontend/package-lock.json ./
RUN npm ci --no-audit --no-fund --loglevel=error
COPY frontend/ ./
# the paper's numbers beside the user's runs (src/lib/paper.ts imports them at build time)
COPY results/paper.json ../results/paper.json
RUN npm run build

FROM python:3.11-slim
ARG TORCH_VARIANT=cpu
ARG TORCH_VERSION=2.13.0
# optional dependency groups of pyproject.toml ("ray" brings the Ray executor and `ray start`)
ARG EXTRAS="ray"
ENV PYTHONUNBUFFERED=1 \
    MUJOCO_GL=egl \
    ANYCOST_HOST=0.0.0.0 \
    ANYCOST_DATA_DIR=/data

# EGL/GL for MuJoCo's offscreen rendering of rollouts
RUN apt-get update \
 && apt-get install -y --no-install-recommends libegl1 libgl1 libglib2.0-0 \
 && rm -rf /var/lib/apt/lists/* \
 && pip install --no-cache-dir uv==0.13.15

WORKDIR /app
COPY pyproject.toml uv.lock README.md ./
RUN uv export --frozen --no-dev --no-hashes --no-emit-project \
        $(for e in $EXTRAS; do printf -- '--extra %s ' "$e"; done) -o /tmp/requirements.txt \
 && grep -v '^torch==' /tmp/requirements.txt > /tmp/requirements-no-torch.txt \
 && uv pip install --system --no-cache --compile-bytecode "torch==${TORCH_VERSION}" \
        --index-url "https://download.pytorch.org/whl/${TORCH_VARIANT}" \
 && uv pip install --system --no-cache --compile-bytecode -r /tmp/requirements-no-torch.txt

COPY backend backend
COPY trainer trainer
COPY storage storage
COPY --from=dashboard /src/frontend/dist frontend/dist
# editable: the server finds frontend/dist and launches `python -m trainer` from /app
# Bytecode compiled at build (--compile-bytecode above, compileall here): the user the server
# runs as cannot write site-packages or /app, so without it every trainer the server launches
# would compile torch's and its own sources again (seconds of each job's start).
RUN uv pip install --system --no-cache --no-deps -e . \
 && python -m compileall -q backend trainer storage \
 && useradd --create-home --uid 1000 anycost \
 && mkdir -p /data && chown anycost /data
USER anycost
VOLUME /data
EXPOSE 8000
ENTRYPOINT ["anycost"]
CMD ["serve"]
