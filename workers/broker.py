"""The dramatiq entry point of ``slimloc worker``: ``dramatiq workers.broker``.

Importing it configures the RedisBroker from the settings (``QUEUE_URL``), declares the
``run_job`` actor and adds the recovery middleware, which runs
:func:`app.jobs.recover_stale_jobs` in every worker process every ``recovery_interval_s``
so that a job whose worker died is requeued even when no message for it is redelivered.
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

    def after_worker_boot(self, broker: Any, worker: Any) -> None:
        from workers.tasks import load_handler_modules, warm_up_forkserver

        load_handler_modules(self.settings)
        # Start the forkserver that job processes come from now, not when the first job
        # arrives (it imports the worker modules once).
        warm_up_forkserver()
        threading.Thread(target=self._recover_forever, name="slimloc-recovery", daemon=True).start()

    def before_worker_shutdown(self, broker: Any, worker: Any) -> None:
        from workers.queue import WORKER_SHUTDOWN

        self._stop.set()
        WORKER_SHUTDOWN.set()

    def _recover_forever(self) -> None:
        from app.db import get_engine, session_factory
        from app.jobs import recover_stale_jobs

        make_session = session_factory(get_engine(self.settings.database_url))
        while not self._stop.wait(float(self.settings.recovery_interval_s or 1.0)):
            try:
                with make_session() as session:
                    recovered = recover_stale_jobs(session=session, settings=self.settings)
                if recovered:
                    logger.warning("recovered %d job(s) of dead workers", recovered)
            except Exception:
                logger.exception("stale-job recovery failed")


settings = get_settings()
if settings.queue_url is None:
    raise RuntimeError("QUEUE_URL is not set: `slimloc worker` consumes a Redis queue")
run_job = dramatiq_actor(settings)
broker = run_job.broker
broker.add_middleware(RecoveryMiddleware(settings))
dramatiq.set_broker(broker)
