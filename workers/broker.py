"""The broker of a ``slimloc worker`` process (workers.supervisor imports it in each one).

Importing it configures the RedisBroker from the settings (``QUEUE_URL``), declares the
``run_job`` actor and adds the recovery middleware, which runs one :func:`app.jobs.reconcile`
pass in every worker process every ``recovery_interval_s``: a job whose worker died is
requeued even when no message for it is redelivered, a queued job whose message was lost is
sent again, and dead processes' staging folders are removed.
"""

from __future__ import annotations

import logging
import threading
from typing import Any

import dramatiq
from dramatiq.middleware import Middleware

from app.config import Settings, get_settings
from workers.queue import dramatiq_actor

logger = logging.getLogger(__name__)


class RecoveryMiddleware(Middleware):
    """Periodic recovery of dead workers' jobs, in each dramatiq worker process."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self._stop = threading.Event()

    def before_worker_boot(self, broker: Any, worker: Any) -> None:
        from workers.tasks import load_handler_modules, warm_up_forkserver

        load_handler_modules(self.settings)
        # Start the forkserver that job processes come from now, before the consumers take
        # a message, not when the first job arrives: it imports the cores and compiles the
        # kernels once (workers.forkserver_init).
        warm_up_forkserver()

    def after_worker_boot(self, broker: Any, worker: Any) -> None:
        threading.Thread(target=self._recover_forever, name="slimloc-recovery", daemon=True).start()

    def before_worker_shutdown(self, broker: Any, worker: Any) -> None:
        from workers.queue import WORKER_SHUTDOWN

        self._stop.set()
        WORKER_SHUTDOWN.set()

    def _recover_forever(self) -> None:
        from app.db import get_engine, session_factory
        from app.jobs import reconcile

        make_session = session_factory(get_engine(self.settings.database_url))
        while not self._stop.wait(float(self.settings.recovery_interval_s or 1.0)):
            try:
                with make_session() as session:
                    done = reconcile(session=session, settings=self.settings)
                if done.get("recovered"):
                    logger.warning("recovered %d job(s) of dead workers", done["recovered"])
            except Exception:
                logger.exception("recovery pass failed")


settings = get_settings()
if settings.queue_url is None:
    raise RuntimeError("QUEUE_URL is not set: `slimloc worker` consumes a Redis queue")
run_job = dramatiq_actor(settings)
broker = run_job.broker
broker.add_middleware(RecoveryMiddleware(settings))
dramatiq.set_broker(broker)
