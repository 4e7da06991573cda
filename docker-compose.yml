# anycost on Docker Compose: the API + dashboard, a job worker, PostgreSQL, and (profile "ray")
# a Ray head and worker.
#
#   docker compose up --build                      # http://127.0.0.1:8000/ ; jobs run in `worker`
#   ANYCOST_WORKER_EXECUTOR=ray RAY_AUTH_TOKEN=$(openssl rand -hex 32) \
#     docker compose --profile ray up --build      # jobs go to the Ray cluster instead
#
# The backend only queues jobs (ANYCOST_EXECUTOR=off); the worker claims them from the shared
# database. Run more workers with `--scale worker=N`: claims are atomic on PostgreSQL. Artifacts
# live on the `data` volume, mounted wherever a trainer may run. For an existing PostgreSQL or
# Ray cluster, set ANYCOST_DATABASE_URL or ANYCOST_RAY_ADDRESS (see the README).
# CUDA: build with ANYCOST_TORCH_VARIANT=cu128 and give the worker (or ray-worker) a GPU with a
# `deploy.resources.reservations.devices` entry in a compose override file.

x-anycost: &anycost
  build:
    context: .
    args:
      TORCH_VARIANT: ${ANYCOST_TORCH_VARIANT:-cpu}
  image: anycost:latest
  volumes:
    - data:/data
  restart: unless-stopped

x-anycost-env: &anycost-env
  ANYCOST_DATABASE_URL: ${ANYCOST_DATABASE_URL:-postgresql://anycost:${POSTGRES_PASSWORD:-anycost}@postgres:5432/anycost}
  ANYCOST_DATA_DIR: /data
  ANYCOST_API_TOKEN: ${ANYCOST_API_TOKEN:-}
  RAY_AUTH_TOKEN: ${RAY_AUTH_TOKEN:-}

services:
  postgres:
    image: postgres:16
    environment:
      POSTGRES_USER: anycost
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:-anycost}
      POSTGRES_DB: anycost
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U anycost -d anycost"]
      interval: 5s
      timeout: 5s
      retries: 12
    restart: unless-stopped

  backend:
    <<: *anycost
    command: ["serve", "--host", "0.0.0.0", "--port", "8000"]
    environment:
      <<: *anycost-env
      ANYCOST_EXECUTOR: "off"
    ports:
      - "127.0.0.1:8000:8000"
    depends_on:
      postgres:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/health', timeout=3)"]
      interval: 10s
      timeout: 5s
      retries: 6
      start_period: 20s

  worker:
    <<: *anycost
    command: ["worker"]
    environment:
      <<: *anycost-env
      ANYCOST_EXECUTOR: ${ANYCOST_WORKER_EXECUTOR:-local}
      ANYCOST_RAY_ADDRESS: ${ANYCOST_RAY_ADDRESS:-http://ray-head:8265}
    depends_on:
      backend:
        condition: service_healthy  # the backend migrates the schema first
    # running trainers get SIGTERM, checkpoint, and are requeued to resume on the next start
    stop_grace_period: 45s

  ray-head:
    <<: *anycost
    profiles: ["ray"]
    entrypoint: ["ray"]
    command: ["start", "--head", "--block", "--port", "6379", "--dashboard-host", "0.0.0.0", "--dashboard-port", "8265", "--disable-usage-stats"]
    environment:
      <<: *anycost-env
    shm_size: 2gb

  ray-worker:
    <<: *anycost
    profiles: ["ray"]
    entrypoint: ["ray"]
    command: ["start", "--address", "ray-head:6379", "--block", "--disable-usage-stats"]
    environment:
      <<: *anycost-env
    depends_on:
      - ray-head
    shm_size: 2gb

volumes:
  data:
  pgdata:
