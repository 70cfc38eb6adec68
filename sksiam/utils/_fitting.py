"""A fit that raises leaves its estimator as it was."""

import functools

__all__ = []


def restore_on_error(fit):
    """Decorate a ``fit`` method: when it raises, put the estimator's state back.

    The checks of a fit run after some fitted attributes are read from the
    new data (``classes_``, the window shape, the routing keys), so a refit
    refused part way would otherwise mix new attributes with the old models:
    predictions that fail oddly, or come out under the wrong labels. A first
    fit that raises leaves the estimator unfitted.

    The copy is shallow: models that a fit trains in place (``warm_start``)
    keep what the failed fit did to them.
    """

    @functools.wraps(fit)
    def wrapper(self, *args, **kwargs):
        before = dict(self.__dict__)
        try:
            return fit(self, *args, **kwargs)
        except BaseException:
            self.__dict__.clear()
            self.__dict__.update(before)
            raise

    return wrapper
