"""Service settings: one ``Settings`` object read from the environment or ``.env``.

Every field is set by the upper-case environment variable of its name (``DATABASE_URL``,
``QUEUE_URL``, ``STORAGE_DIR``, ``WORKERS``, ...). Defaults give a working single-machine
service: an SQLite file and an artifact folder under ``DATA_DIR`` and embedded worker processes.
Scale-out sets ``DATABASE_URL=postgresql+psycopg://...``, ``QUEUE_URL=redis://...`` and a
``STORAGE_DIR`` on a mount shared by the API and every worker.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Literal

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_file=".env", extra="ignore")

    data_dir: Path = Path("data")
    # None: an SQLite file ``data_dir/slimloc.db`` (filled in by the validator below).
    database_url: str = ""
    # None: jobs run in worker processes started by `slimloc serve` (they claim rows from SQL);
    # redis://...: jobs go through dramatiq's Redis broker to `slimloc worker` processes.
    queue_url: str | None = None
    # Redis key prefix of the dramatiq broker; distinct deployments (or test runs) on one Redis
    # use distinct namespaces.
    queue_namespace: str = "slimloc"
    queue_name: str = "slimloc-jobs"
    # A dramatiq worker that has not heartbeaten Redis for this long is dead: its unacknowledged
    # messages are redelivered to other workers (dramatiq's RedisBroker heartbeat_timeout).
    queue_heartbeat_timeout_s: float = Field(default=20.0, gt=0)
    # Out of a million Redis commands, how many run the broker's maintenance (requeueing the
    # messages of dead workers). dramatiq's default (1000) makes redelivery take minutes on an
    # idle queue; 50,000 makes it a few seconds.
    queue_maintenance_chance: int = Field(default=50_000, ge=1, le=1_000_000)
    # A message whose job row cannot be reached (database down) is retried with exponential
    # backoff (1 s doubling, at most 30 s) for at least this long before dramatiq gives it up.
    queue_retry_window_s: float = Field(default=600.0, gt=0)
    storage_dir: Path | None = None
    workers: int = Field(default=2, ge=0)

    max_upload_bytes: int = Field(default=2 * 1024**3, gt=0)
    max_archive_members: int = Field(default=20_000, gt=0)
    # An archive may expand to at most MAX_COMPRESSION_RATIO times its own size once
    # extracted (photos do not compress; model files a few times), and never beyond
    # MAX_UNCOMPRESSED_BYTES (default: MAX_UPLOAD_BYTES x MAX_COMPRESSION_RATIO).
    max_compression_ratio: float = Field(default=4.0, ge=1.0, allow_inf_nan=False)
    max_uncompressed_bytes: int | None = Field(default=None, gt=0)
    max_image_pixels: int = Field(default=50_000_000, gt=0)
    # /readyz reports not ready while the storage has less free space than this (an upload or
    # a published version needs room; a full disk fails jobs at their last step).
    min_free_bytes: int = Field(default=1024**3, ge=0)

    # A running job's supervisor writes heartbeat_at this often; a running job whose heartbeat is
    # older than stale_after_s belongs to a dead process and is recovered.
    heartbeat_interval_s: float = Field(default=2.0, gt=0)
    stale_after_s: float = Field(default=30.0, gt=0)
    # How often every worker looks for stale jobs (default: stale_after_s / 2).
    recovery_interval_s: float | None = Field(default=None, gt=0)
    # After a cancel request the job's core gets this long to stop on its own (should_stop)
    # before its process is killed.
    cancel_grace_s: float = Field(default=10.0, ge=0)
    # Embedded workers look for queued jobs this often when nobody wakes them.
    poll_interval_s: float = Field(default=1.0, gt=0)
    max_attempts: int = Field(default=3, ge=1)
    # A queued row at least this old with no message in the queue lost its message (scale-out):
    # the recovery loop sends it again.
    enqueue_grace_s: float = Field(default=10.0, ge=0)

    # Modules imported by every worker process before it runs jobs; each may add kinds to
    # workers.tasks.JOB_HANDLERS (JSON list in the environment: '["my_pkg.jobs"]').
    job_handler_modules: list[str] = Field(default_factory=list)

    # Threads that run the API's requests (anyio's thread pool); the database connection pool
    # holds as many connections.
    api_threads: int = Field(default=40, ge=1, le=1000)

    # How long start-up (migrate) keeps trying to reach the database, with a backoff doubling
    # from 0.5 s to 5 s, before it gives up: the API and workers may start before the database.
    db_connect_timeout_s: float = Field(default=60.0, ge=0)

    # Logs (app.logs): "json" (one object a line), "text", or "auto" (text when stderr is a
    # terminal, else json); the level of the root logger.
    log_format: Literal["auto", "json", "text"] = "auto"
    log_level: Literal["DEBUG", "INFO", "WARNING", "ERROR", "CRITICAL"] = "INFO"
    # Metrics (app.metrics): true lets anyone read GET /metrics; false (the default) asks for a
    # read-scope key. METRICS_DIR holds the processes' metric files (PROMETHEUS_MULTIPROC_DIR
    # wins when set); default DATA_DIR/metrics. METRICS_PORT: `slimloc worker` serves its own
    # processes' metrics at http://HOST:METRICS_PORT/metrics (none when unset).
    metrics_public: bool = False
    metrics_dir: Path | None = None
    metrics_port: int | None = Field(default=None, ge=1, le=65535)

    host: str = "127.0.0.1"
    port: int = Field(default=8000, ge=0, le=65535)

    # Access control (app/api/auth.py): "required" asks every operation but /healthz and
    # /readyz for an API key; "off" lets anyone who reaches the port act as admin.
    auth: Literal["required", "off"] = "required"
    # Per-key limits (app/services/quotas.py); 0 means unlimited.
    quota_bytes: int = Field(default=0, ge=0)
    quota_jobs: int = Field(default=0, ge=0)
    localize_rate: float = Field(default=0.0, ge=0)
    # Versions kept per database after each publish, oldest pruned first; 0 keeps all.
    keep_versions: int = Field(default=0, ge=0)
    # Bytes of built version archives kept for later downloads, least recently used evicted
    # first; 0 keeps none (every download is built, sent and removed).
    archive_cache_bytes: int = Field(default=1024**3, ge=0)
    # Bytes of read answers kept in memory while the database does not change
    # (app/api/read_cache.py); 0 turns that cache off.
    read_cache_bytes: int = Field(default=32 * 1024**2, ge=0)
    # The sweep leaves files younger than this alone: an upload or publish may be renaming
    # them into place right now, a moment before its row commits.
    sweep_grace_s: float = Field(default=3600.0, ge=0)

    @model_validator(mode="after")
    def _derive_paths(self) -> Settings:
        if not self.database_url:
            self.database_url = f"sqlite:///{(self.data_dir / 'slimloc.db').resolve()}"
        if self.storage_dir is None:
            self.storage_dir = self.data_dir / "artifacts"
        if self.metrics_dir is None:
            self.metrics_dir = self.data_dir / "metrics"
        if self.recovery_interval_s is None:
            self.recovery_interval_s = self.stale_after_s / 2
        if self.queue_url == "":
            self.queue_url = None
        if self.stale_after_s <= self.heartbeat_interval_s:
            raise ValueError(
                "STALE_AFTER_S must be larger than HEARTBEAT_INTERVAL_S "
                f"(got {self.stale_after_s} <= {self.heartbeat_interval_s})"
            )
        return self

    @property
    def artifacts_dir(self) -> Path:
        """``storage_dir`` as a non-optional path (the validator always sets it)."""
        assert self.storage_dir is not None
        return self.storage_dir

    @property
    def uncompressed_limit(self) -> int:
        """``max_uncompressed_bytes``, or its default tied to the upload limit."""
        if self.max_uncompressed_bytes is not None:
            return self.max_uncompressed_bytes
        return int(self.max_upload_bytes * self.max_compression_ratio)

    @property
    def embedded(self) -> bool:
        """True when jobs run in worker processes started by ``slimloc serve``."""
        return self.queue_url is None


@lru_cache
def get_settings() -> Settings:
    """The process's settings, read once. Tests call ``get_settings.cache_clear()`` after
    changing the environment, or pass a ``Settings`` object explicitly."""
    return Settings()
