# syntax=docker/dockerfile:1
# The gait explorer: the REST API and browser UI on :8000, the live 3D view on :8080.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1

WORKDIR /app

# Dependencies first, so that code changes do not reinstall them.
COPY pyproject.toml README.md ./
RUN python - <<'PY' > /tmp/requirements.txt
import tomllib
print("\n".join(tomllib.load(open("pyproject.toml", "rb"))["project"]["dependencies"]))
PY
RUN pip install -r /tmp/requirements.txt

COPY gaitcore ./gaitcore
COPY server ./server
COPY static ./static
RUN pip install --no-deps . && useradd --create-home --uid 10001 explorer
USER explorer

EXPOSE 8000 8080
HEALTHCHECK --interval=30s --timeout=5s --start-period=30s --retries=3 \
    CMD python -c "import urllib.request, sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/api/health', timeout=4).status != 200)"

CMD ["gait-explorer", "serve", "--host", "0.0.0.0", "--port", "8000", "--viz-host", "0.0.0.0", "--viz-port", "8080"]
