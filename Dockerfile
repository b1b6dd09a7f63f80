# The image every compose service runs: pushlab and its dependencies on Debian 12 (bookworm).
FROM python:3.11-slim-bookworm
WORKDIR /app
COPY scripts/setup-system.sh scripts/setup-system.sh
RUN bash scripts/setup-system.sh && rm -rf /var/lib/apt/lists/*
COPY . /app
RUN pip install --no-cache-dir /app
ENTRYPOINT []
