"""placeholder"""
def write_dataset(*a, **k):
    raise NotImplementedError
