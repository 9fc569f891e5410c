"""The project's own exception types. Every error a user can cause is one of these."""


class HandbenchError(Exception):
    """Base class: a problem a user can act on, with a message that names it.

    `field` names the offending input (a joint, a file, a request field) when there is one.
    """

    code = "handbench_error"

    def __init__(self, message: str, *, field: str | None = None):
        super().__init__(message)
        self.message = message
        self.field = field


class UrdfError(HandbenchError):
    """A URDF file that cannot be loaded: malformed, hostile, or inconsistent."""

    code = "invalid_urdf"


class MeshError(HandbenchError):
    """A mesh file that is missing, unreadable, escapes its folder, or is unfit for its use."""

    code = "invalid_mesh"


class HandNotFoundError(HandbenchError):
    """No hand with that id in the library or among the uploads."""

    code = "hand_not_found"


class ObjectNotFoundError(HandbenchError):
    """No object (preset or uploaded mesh) with that id."""

    code = "object_not_found"


class InvalidInputError(HandbenchError):
    """A value that is out of range, of the wrong shape, NaN, or names something that does not exist."""

    code = "invalid_input"


class UnreachableError(HandbenchError):
    """An inverse-kinematics target outside the finger's workspace."""

    code = "unreachable"


class SingularConfigurationError(HandbenchError):
    """A Jacobian too close to singular for the requested inverse map."""

    code = "singular_configuration"


class ForbiddenError(HandbenchError):
    """An action the resource does not allow, e.g. deleting a library hand."""

    code = "forbidden"


class ConflictError(HandbenchError):
    """A resource with that id exists already (upload of a duplicate id)."""

    code = "conflict"


class PayloadTooLargeError(HandbenchError):
    """An upload or request body over a size, file-count or decompressed-size cap."""

    code = "payload_too_large"


class InsufficientStorageError(HandbenchError):
    """An upload that would take the data folder's uploads over their storage quota (507)."""

    code = "insufficient_storage"


class UnsupportedMediaError(HandbenchError):
    """A file of a type the endpoint does not accept."""

    code = "unsupported_media_type"


class WorkCancelledError(HandbenchError):
    """Numerical work stopped at a checkpoint: its time budget ran out or its caller cancelled it
    (see `app.core.budget`)."""

    code = "timeout"


class UnassemblableError(InvalidInputError):
    """A linkage whose loop cannot close at the requested configuration (a link too short or too long); an
    invalid input (422 over HTTP) with a code of its own."""

    code = "unassemblable"
