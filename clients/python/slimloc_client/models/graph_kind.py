from enum import StrEnum

class GraphKind(StrEnum):
    COVISIBILITY = "covisibility"
    TFIDF = "tfidf"

    def __str__(self) -> str:
        return str(self.value)
