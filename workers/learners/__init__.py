"""Learners (ch. 4, 5): trained offline from replayed MCAP logs, then serving queries over the bus. One package per
learner: `contact` (where to push, ch. 4)."""

from workers.worker_registry import Flag, WorkerEntry

WORKERS = (WorkerEntry(
    name="learner", command="learner", help="the contact learner worker (learn/contact/score)",
    worker="workers.learners.contact.worker:ContactLearnerWorker",
    config="workers.learners.contact.worker:ContactLearnerConfig", config_name="learner",
    flags=(Flag("learner", "learner", dict(choices=["contact"], help="which learner: contact (ch. 4)")),
           Flag("--model", "models", dict(action="append", help="a model file to serve (repeat: one per kind)")),
           Flag("--learn", "learn", dict(action="store_true", default=None,
                                         help="learn from the pushes heard on the bus (pushlab replay --fast)")),
           Flag("--out", "out", dict(help="with --learn: the folder to write the fitted models to on exit")),
           Flag("--score", "score", dict(choices=["tracked", "true"], help="with --learn: the score to train on")))),)
