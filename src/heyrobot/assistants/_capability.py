"""The capability assistant: can the current cost satisfy the query?"""

from __future__ import annotations

from collections.abc import Sequence

from heyrobot.assistants._base import (
    Asked,
    AssistantBase,
    ask_validated,
    behavior_context,
    render_prompt,
)
from heyrobot.assistants._models import CapabilityAnswer
from heyrobot.costs import Behavior
from heyrobot.llm import Message

__all__ = ["CapabilityAssistant"]


class CapabilityAssistant(AssistantBase):
    """Routes a query: a new cost, perception of the surroundings, or an update.

    Args:
        llm: The language model.
        max_retries: Retries after an invalid answer.
        prompt_dir: A directory whose ``capability.md`` overrides the packaged prompt.

    Raises:
        ConfigError: For an invalid ``max_retries``.
    """

    prompt_name = "capability"

    def messages(
        self, query: str, behavior: Behavior, *, history: Sequence[str] = ()
    ) -> list[Message]:
        """The messages sent for ``query``."""
        context = {
            "assistant": "capability",
            "query": query,
            "history": list(history),
            "cost": behavior_context(behavior),
        }
        text = render_prompt(self.prompt_name, context, prompt_dir=self._prompt_dir)
        return [Message(role="user", text=text)]

    def decide(
        self, query: str, behavior: Behavior, *, history: Sequence[str] = ()
    ) -> CapabilityAnswer:
        """Decide the route of ``query`` given the current ``behavior``.

        Raises:
            AssistantError: If no valid answer came within the retries.
            LLMError: If the model could not be reached or refused.
        """
        return self.ask(query, behavior, history=history).value

    def ask(
        self, query: str, behavior: Behavior, *, history: Sequence[str] = ()
    ) -> Asked[CapabilityAnswer]:
        """Like :meth:`decide`, also reporting the number of calls made."""
        return ask_validated(
            self._llm,
            self.messages(query, behavior, history=history),
            CapabilityAnswer,
            _check,
            max_retries=self._max_retries,
            assistant="capability",
        )


def _check(answer: CapabilityAnswer) -> CapabilityAnswer:
    return answer
