from enum import StrEnum

class ReductionKind(StrEnum):
    BOTH = "both"
    KEYFRAMES = "keyframes"
    POINTS = "points"

    def __str__(self) -> str:
        return str(self.value)
