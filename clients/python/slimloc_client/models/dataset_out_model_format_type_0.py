from enum import StrEnum

class DatasetOutModelFormatType0(StrEnum):
    BUNDLER = "bundler"
    COLMAP = "colmap"
    NVM = "nvm"

    def __str__(self) -> str:
        return str(self.value)
