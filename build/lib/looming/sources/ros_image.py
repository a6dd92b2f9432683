"""``sensor_msgs/Image`` and ``sensor_msgs/CompressedImage`` <-> numpy, without ROS.

Decoded images follow looming's convention: BGR ``(H, W, 3) uint8`` or grey ``(H, W) uint8``.
Supported raw encodings: ``mono8``, ``bgr8``, ``rgb8``, ``bgra8``, ``rgba8``, ``mono16`` (scaled to
8 bits by ``>> 8``), and the 8-bit Bayer encodings (demosaiced to BGR).
"""

from __future__ import annotations

import cv2
import numpy as np

from looming.errors import SourceError

#: raw encodings this module decodes: name -> (channels, bytes per channel).
ENCODINGS: dict[str, tuple[int, int]] = {
    "mono8": (1, 1),
    "8uc1": (1, 1),
    "bgr8": (3, 1),
    "rgb8": (3, 1),
    "8uc3": (3, 1),
    "bgra8": (4, 1),
    "rgba8": (4, 1),
    "8uc4": (4, 1),
    "mono16": (1, 2),
    "16uc1": (1, 2),
    "bayer_rggb8": (1, 1),
    "bayer_bggr8": (1, 1),
    "bayer_gbrg8": (1, 1),
    "bayer_grbg8": (1, 1),
}

# OpenCV names Bayer patterns by the second row's first two pixels, ROS by the first row's.
_BAYER = {
    "bayer_rggb8": cv2.COLOR_BayerBG2BGR,
    "bayer_bggr8": cv2.COLOR_BayerRG2BGR,
    "bayer_gbrg8": cv2.COLOR_BayerGR2BGR,
    "bayer_grbg8": cv2.COLOR_BayerGB2BGR,
}


def decode_image(encoding: str, height: int, width: int, step: int, data: bytes | np.ndarray,
                 is_bigendian: bool = False) -> np.ndarray:
    """The pixels of a ``sensor_msgs/Image`` as BGR ``(H, W, 3)`` or grey ``(H, W)`` ``uint8``.

    Args:
        encoding: the message's ``encoding`` field (case-insensitive).
        height, width: image size, px.
        step: bytes per row (may exceed ``width * channels * bytes`` with row padding).
        data: the ``data`` field (bytes, or a ``uint8`` array as rosbags gives it).
        is_bigendian: byte order of 16-bit encodings.

    Raises:
        SourceError: an unsupported encoding or a buffer too short for the stated size.
    """
    enc = encoding.lower()
    if enc not in ENCODINGS:
        raise SourceError(
            f"unsupported image encoding '{encoding}' (supported: {', '.join(sorted(ENCODINGS))})"
        )
    channels, depth = ENCODINGS[enc]
    buf = np.frombuffer(data, np.uint8) if not isinstance(data, np.ndarray) else data.reshape(-1)
    row_bytes = width * channels * depth
    if height <= 0 or width <= 0 or step < row_bytes or buf.size < step * (height - 1) + row_bytes:
        raise SourceError(
            f"image message holds {buf.size} bytes, too few for {width}x{height} {encoding} "
            f"with step {step}"
        )
    if buf.size < step * height:  # a last row without its padding
        buf = np.concatenate([buf, np.zeros(step * height - buf.size, np.uint8)])
    rows = buf[: step * height].reshape(height, step)[:, :row_bytes]
    if depth == 2:
        dtype = ">u2" if is_bigendian else "<u2"
        grey16 = np.ascontiguousarray(rows).view(dtype).reshape(height, width)
        return (grey16 >> 8).astype(np.uint8)
    pixels = np.ascontiguousarray(rows).reshape(height, width, channels)
    if channels == 1:
        grey = pixels[:, :, 0]
        if enc in _BAYER:
            return cv2.cvtColor(grey, _BAYER[enc])
        return grey
    if enc == "rgb8":
        return cv2.cvtColor(pixels, cv2.COLOR_RGB2BGR)
    if enc == "rgba8":
        return cv2.cvtColor(pixels, cv2.COLOR_RGBA2BGR)
    if channels == 4:
        return cv2.cvtColor(pixels, cv2.COLOR_BGRA2BGR)
    return pixels


def decode_compressed(data: bytes | np.ndarray) -> np.ndarray:
    """The pixels of a ``sensor_msgs/CompressedImage`` (JPEG, PNG, ...) as BGR or grey ``uint8``.

    Raises:
        SourceError: the bytes are not an image OpenCV can decode.
    """
    buf = np.frombuffer(data, np.uint8) if not isinstance(data, np.ndarray) else data.reshape(-1)
    image = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
    if image is None:
        raise SourceError(f"compressed image message of {buf.size} bytes cannot be decoded")
    if image.dtype == np.uint16:
        image = np.right_shift(image, 8).astype(np.uint8)
    elif image.dtype != np.uint8:
        image = cv2.convertScaleAbs(image)
    if image.ndim == 3 and image.shape[2] == 4:
        image = cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
    return image


def encode_image(image: np.ndarray) -> tuple[str, int, int, int, bytes]:
    """``(encoding, height, width, step, data)`` of a BGR or grey ``uint8`` image, for building a
    ``sensor_msgs/Image`` (``bgr8`` or ``mono8``)."""
    if image.dtype != np.uint8:
        raise ValueError(f"encode_image needs uint8 pixels, got {image.dtype}")
    image = np.ascontiguousarray(image)
    if image.ndim == 2:
        h, w = image.shape
        return "mono8", h, w, w, image.tobytes()
    if image.ndim == 3 and image.shape[2] == 3:
        h, w = image.shape[:2]
        return "bgr8", h, w, 3 * w, image.tobytes()
    raise ValueError(f"encode_image needs (H, W) or (H, W, 3), got {image.shape}")


def stamp_to_s(sec: int, nanosec: int) -> float:
    """A ROS time (``sec``, ``nanosec``) in float seconds."""
    return float(sec) + float(nanosec) * 1e-9


def s_to_stamp(t_s: float) -> tuple[int, int]:
    """Float seconds as a ROS time ``(sec, nanosec)`` (rounded to the nanosecond)."""
    total_ns = int(round(t_s * 1e9))
    return total_ns // 1_000_000_000, total_ns % 1_000_000_000
