"""Use a real language model: OpenAI, or any OpenAI-compatible local server.

Set OPENAI_API_KEY for OpenAI, or HEYROBOT_LLM to a spec string such as
``openai:llama3.1@http://localhost:11434/v1`` (Ollama) for a local server. Without either, this
example says so and exits.
"""

import os
import sys

from heyrobot import Navigator, scenarios
from heyrobot.llm_spec import from_spec


def main() -> int:
    spec = os.environ.get("HEYROBOT_LLM")
    if spec is None and os.environ.get("OPENAI_API_KEY"):
        spec = "openai:gpt-4o-mini"
    if spec is None:
        print("set OPENAI_API_KEY or HEYROBOT_LLM=openai:MODEL@BASE_URL to run this example")
        return 0
    llm = from_spec(spec)
    with Navigator(scenarios.make("corridor", seed=0), llm=llm, seed=0) as nav:
        future = nav.schedule("You are navigating through a hospital.", at=1.0)
        episode = nav.run(max_time=30.0)
        print(future.result().summary)
        for call in llm.calls:
            print(f"{call.response_model}: {call.latency_s:.2f} s, {call.attempts} attempt(s)")
    print(f"mean speed {episode.metrics().mean_speed:.2f} m/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
