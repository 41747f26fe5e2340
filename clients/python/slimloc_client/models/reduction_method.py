from enum import StrEnum

class ReductionMethod(StrEnum):
    EXACT = "exact"
    GREEDY = "greedy"
    ILP = "ilp"

    def __str__(self) -> str:
        return str(self.value)
