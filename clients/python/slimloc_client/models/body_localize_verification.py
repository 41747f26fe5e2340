from enum import StrEnum

class BodyLocalizeVerification(StrEnum):
    DEFAULT = "default"
    PAPER = "paper"

    def __str__(self) -> str:
        return str(self.value)
