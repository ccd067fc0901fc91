class Dict:
    def __init__(self, spaces):
        self.spaces = spaces
