from enum import StrEnum

class PointWeights(StrEnum):
    UNIFORM = "uniform"
    VISIBILITY = "visibility"

    def __str__(self) -> str:
        return str(self.value)
