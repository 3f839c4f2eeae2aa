"""A controller wrapper for the tests that keeps every tick's QP data (``last_qp``) of iol-lmpc."""


class Recording:
    def __init__(self, inner):
        self.inner, self.robot, self.Settings, self.recorded = inner, inner.robot, inner.Settings, []

    def reset(self, observation):
        self.inner.reset(observation)

    def step(self, observation):
        result = self.inner.step(observation)
        self.recorded.append(dict(self.inner.last_qp))
        return result
