"""Studies: many independent tracking trials, aggregated with confidence intervals.

``run_study(StudyConfig(definition, out))`` runs a :class:`StudyDefinition`
(a built-in one from :func:`builtin_study`, or one read with
:meth:`StudyDefinition.from_json`); see docs/ARCHITECTURE.md, "Studies".
"""

from evaluation.study.builtins import BUILTIN_STUDIES, builtin_study
from evaluation.study.definition import StudyDefinition
from evaluation.study.runner import StudyConfig, run_study

__all__ = ["BUILTIN_STUDIES", "StudyConfig", "StudyDefinition", "builtin_study", "run_study"]
