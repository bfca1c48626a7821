"""The generated interface of one model: its manifest and its compiled functions.

:class:`Library` is the one reader of a model's manifest ``nsctrl_<id>.json``
(docs/controller.md, "Layouts"; docs/controller.md, "The Library"): the layouts of
the vectors p, c, s, y, d, x, packing values into them and unpacking them by block
name, block offsets, the names of the generated functions, and the calls into the
compiled extension (``csrc/``): a function with bound trailing inputs, the closed loop
``simulate``, the Franka cycle ``cycle``, the command table's ``command`` and
``command_table`` and the
continuous loop ``integrate``, by named fields. The layout helpers are :mod:`nsctrl.layout`. A layout or signature change of the generated code breaks here, naming
the block or the field, and nowhere else.

Vector groups (the keys of the manifest's ``params``): ``"robot"`` (p, one
layout), ``"disturbance"`` (``d``), ``"<kind>_<task>"`` of a sampled law
(``c``, ``s``, ``y``), ``"tpid"`` (``c``, ``x``, ``y``).
"""

from __future__ import annotations

import numpy as np

from . import build
from .layout import Layout, offset, pack, size, unpack  # noqa: F401 - the layout helpers, re-exported


class Library:
    """The manifest and the compiled extension of one generated model.

    Parameters
    ----------
    model_id : str
        The generated model (``planar4_...``, ``urdf7_...``); compiled on first use
        (:func:`nsctrl.build.load`).

    Attributes
    ----------
    model_id, prefix : str
        The model id and the C prefix ``nsctrl_<id>`` of its functions.
    manifest : dict
        The parsed ``nsctrl_<id>.json``.
    n, task_dim : int
        Joints, and the dimension of the position task (2 planar, 3 spatial).
    """

    def __init__(self, model_id: str):
        self.model_id = model_id
        self.manifest = build.manifest(model_id)
        self.prefix = self.manifest["prefix"]
        self.n = int(self.manifest["n"])
        self.task_dim = int(self.manifest["task_dim"])
        self._ext = build.load(model_id)

    def __repr__(self) -> str:
        return f"Library({self.model_id!r})"

    # -- layouts ----------------------------------------------------------------
    def has(self, group: str) -> bool:
        """Whether the model has generated vectors of this group.

        Parameters
        ----------
        group : str
            ``"pid_pose"``, ``"tpid"``, ... (a key of the manifest's ``params``).
        """
        return group in self.manifest["params"]

    def layout(self, group: str, vector: str | None = None) -> Layout:
        """The layout of a vector of a group: ``[(block, size), ...]`` in vector order.

        Parameters
        ----------
        group : str
            A key of the manifest's ``params``: ``"robot"``, ``"disturbance"``, a
            sampled law ``"<kind>_<task>"`` or ``"tpid"``.
        vector : str or None
            ``"c"``, ``"s"``, ``"y"``, ``"d"`` or ``"x"``; None for ``"robot"`` (p).

        Raises
        ------
        KeyError
            Naming the group or vector the model does not have.
        """
        params = self.manifest["params"]
        if group not in params:
            raise KeyError(f"model {self.model_id} has no generated {group!r} "
                           f"(it has {', '.join(sorted(params))})")
        entry = params[group]
        if (vector is None) != (group == "robot"):
            raise KeyError(f"model {self.model_id}: the robot group has the one vector p, any "
                           f"other a vector name ({group!r}, {vector!r} given)")
        if vector is None:
            return [tuple(b) for b in entry]
        if vector not in entry:
            raise KeyError(f"model {self.model_id}: {group!r} has no vector {vector!r} "
                           f"(it has {', '.join(entry)})")
        return [tuple(b) for b in entry[vector]]

    def layouts(self, group: str) -> dict[str, Layout]:
        """Every vector layout of a group other than ``"robot"``, by vector name.

        Parameters
        ----------
        group : str
            A key of the manifest's ``params``: ``"robot"``, ``"disturbance"``, a
            sampled law ``"<kind>_<task>"`` or ``"tpid"``.
        """
        return {v: self.layout(group, v) for v in self.layout_names(group)}

    def layout_names(self, group: str) -> list[str]:
        """The vectors of a group (``["c", "s", "y"]`` for a sampled law).

        Parameters
        ----------
        group : str
            A key of the manifest's ``params``: ``"robot"``, ``"disturbance"``, a
            sampled law ``"<kind>_<task>"`` or ``"tpid"``.
        """
        if group == "robot" or not self.has(group):
            raise KeyError(f"model {self.model_id} has no generated {group!r} with named vectors")
        return list(self.manifest["params"][group])

    def size(self, group: str, vector: str | None = None) -> int:
        """Entries of a vector of a group.

        Parameters
        ----------
        group : str
            A key of the manifest's ``params``: ``"robot"``, ``"disturbance"``, a
            sampled law ``"<kind>_<task>"`` or ``"tpid"``.
        vector : str or None
            ``"c"``, ``"s"``, ``"y"``, ``"d"`` or ``"x"``; None for ``"robot"`` (p).
        """
        return size(self.layout(group, vector))

    def offset(self, group: str, vector: str | None, block: str) -> int:
        """Offset of a block in a vector of a group.

        Parameters
        ----------
        group : str
            A key of the manifest's ``params``: ``"robot"``, ``"disturbance"``, a
            sampled law ``"<kind>_<task>"`` or ``"tpid"``.
        vector : str or None
            ``"c"``, ``"s"``, ``"y"``, ``"d"`` or ``"x"``; None for ``"robot"`` (p).
        block : str
            The block's name (``"J_n"``, ``"cond_JJT"``, ``"z"``, ...).
        """
        return offset(self.layout(group, vector), block)

    def pack(self, group: str, vector: str | None, values: dict) -> np.ndarray:
        """Pack named values into a vector of a group.

        Parameters
        ----------
        group : str
            A key of the manifest's ``params``: ``"robot"``, ``"disturbance"``, a
            sampled law ``"<kind>_<task>"`` or ``"tpid"``.
        vector : str or None
            ``"c"``, ``"s"``, ``"y"``, ``"d"`` or ``"x"``; None for ``"robot"`` (p).
        values : dict of str to array_like
            One entry per block (SI units, as the layout's block).

        Raises
        ------
        ValueError
            Naming the model, the vector and a missing or ill-sized block.
        """
        try:
            return pack(values, self.layout(group, vector))
        except ValueError as exc:
            where = group if vector is None else f"{group}.{vector}"
            raise ValueError(f"{self.model_id} {where}: {exc}") from None

    def unpack(self, group: str, vector: str | None, array: np.ndarray) -> dict[str, np.ndarray]:
        """Split a vector of a group (or the last axis of an array of them) into named blocks.

        Parameters
        ----------
        group : str
            A key of the manifest's ``params``: ``"robot"``, ``"disturbance"``, a
            sampled law ``"<kind>_<task>"`` or ``"tpid"``.
        vector : str or None
            ``"c"``, ``"s"``, ``"y"``, ``"d"`` or ``"x"``; None for ``"robot"`` (p).
        array : ndarray, (..., size)
            The vector(s); views of it are returned.

        Raises
        ------
        ValueError
            If the last axis is not the vector's size.
        """
        lay = self.layout(group, vector)
        if np.shape(array)[-1] != size(lay):
            where = group if vector is None else f"{group}.{vector}"
            raise ValueError(f"{self.model_id} {where}: expected {size(lay)} entries, got "
                             f"{np.shape(array)[-1]}")
        return unpack(array, lay)

    # -- functions ----------------------------------------------------------------
    @staticmethod
    def name(group: str, part: str) -> str:
        """The name of a generated function of a group: ``<group>_<part>``
        (``pid_pose_step``, ``tpid_rk4``); the one place such names are built.

        Parameters
        ----------
        group : str
            ``"<kind>_<task>"`` or ``"tpid"``.
        part : str
            ``"step"``, ``"init"`` (a sampled law), ``"rk4"``, ``"out"`` (``"tpid"``).
        """
        return f"{group}_{part}"

    def c_name(self, name: str) -> str:
        """The C symbol of a generated function: ``<prefix>_<name>``.

        Parameters
        ----------
        name : str
            The function's name without the prefix (``"rk4"``, ``"pid_position_step"``).
        """
        return f"{self.prefix}_{name}"

    def has_function(self, name: str) -> bool:
        """Whether the model has a generated function.

        Parameters
        ----------
        name : str
            The function's name without the prefix.
        """
        return name in self.manifest["functions"]

    def function(self, name: str, *bound):
        """A generated function with its trailing inputs bound.

        The result is called with the remaining (leading) inputs, or ``.map`` over
        rows of arrays (``csrc/module.c``); it raises ValueError naming an input of
        the wrong size or a non-finite entry.

        Parameters
        ----------
        name : str
            The function's name without the prefix (a key of the manifest's ``functions``).
        *bound : array_like
            Values of its last inputs (e.g. p, or p and c), copied once.

        Raises
        ------
        KeyError
            If the model has no such function.
        """
        if name not in self.manifest["functions"]:
            raise KeyError(f"model {self.model_id} has no generated function {name!r}")
        return self._ext.function(name, *bound)

    # -- closed loops ---------------------------------------------------------------
    def simulate(self, **fields) -> tuple[int, int]:
        """Run the compiled sampled closed loop (``csrc/loop.c``, ``simulate``).

        Parameters
        ----------
        **fields
            Every field by name (the list and meaning are in ``csrc/loop.c`` above
            ``nsctrl_simulate``; :meth:`nsctrl.controller.LoopVectors.loop_fields`
            gives the scenario's). ``q``, ``dq``, ``s`` and the ``rec_*`` arrays are
            written in place.

        Returns
        -------
        (status, k) : (int, int)
            status 0 ok, 1 non-finite state, 2 speed limit, 3 cond(J J^T) stop, 4 joint
            limit stop; k the instant reached.

        Raises
        ------
        TypeError
            Naming a missing, unknown or positional field, or an array whose size is
            not the generated function's.
        """
        return self._ext.simulate(**fields)

    def cycle(self, **fields):
        """One cycle of the Franka torque loop, compiled (``csrc/cycle.c``, ``cycle``).

        Parameters
        ----------
        **fields
            Every field by name (the list and meaning are in ``csrc/cycle.c`` above
            ``nsctrl_cycle``; :func:`nsctrl.franka.loop.bind_cycle` gives them): the law's
            name, its tables, the torque limits, the guards and the recorder's arrays.

        Returns
        -------
        Cycle
            Called as ``cycle(r, k, q, dq) -> code`` each cycle: the law at row k of the
            tables, the limits and guards, row r recorded; code 0, 1 + j (joint j past its
            position guard), -(1 + j) (too fast) or n + 1 (a non-finite law torque).

        Raises
        ------
        TypeError
            Naming a missing, unknown or ill-sized field.
        """
        return self._ext.cycle(**fields)

    def awake(self):
        """Keep the calling thread's core out of idle (``csrc/awake.c``, ``awake``): the thread
        is pinned to the core it runs on, and a thread spinning there at SCHED_IDLE (which
        yields the core to anything else at once) keeps it from halting while the thread
        waits, until ``stop()``. Used around the Franka torque loop (docs/franka.md, "Timing").

        Returns
        -------
        Awake
            With ``cpu`` (the core), ``running`` and ``stop()`` (idempotent; it restores the
            thread's CPU mask).

        Raises
        ------
        OSError
            Naming the system call the system refused.
        """
        return self._ext.awake()

    def command(self, **fields) -> None:
        """Rows of a moving command r from its table (``csrc/command.c``, ``command``), as the
        compiled loop evaluates it every period.

        Parameters
        ----------
        **fields
            By name: ``command`` (the table, :attr:`nsctrl.trajectory.command.Command.table`),
            ``t`` (the times, s, K float64), ``r`` (K rows of r holding the constant parts,
            e.g. :attr:`~nsctrl.trajectory.command.Command.r0`; written in place).

        Raises
        ------
        TypeError
            Naming a missing, unknown or ill-sized field.
        ValueError
            If the table is malformed (naming what is wrong in it).
        """
        self._ext.command(**fields)

    def command_table(self, table: np.ndarray, size: int):
        """A command table read once (``csrc/command.c``, ``command_table``): copied, so that
        later changes to ``table`` do not reach it, and checked once, then evaluated at one time
        per call in constant time whatever its number of segments, as the compiled loop does.

        Parameters
        ----------
        table : ndarray
            The table (:attr:`nsctrl.trajectory.command.Command.table`), C-contiguous float64.
        size : int
            The entries of the command r it writes (the manifest's layout ``r``).

        Returns
        -------
        CommandTable
            Called as ``cmd(t, r) -> None``: the moving parts of r (``size`` float64, holding
            the constant parts) written in place at the time t (s). Its ``table`` is a
            read-only view of the copy.

        Raises
        ------
        TypeError
            If ``table`` is not a C-contiguous float64 array.
        ValueError
            If the table is malformed (naming what is wrong in it, as :meth:`command`).
        """
        return self._ext.command_table(command=table, size=size)

    def integrate(self, **fields) -> tuple[int, int]:
        """Run a compiled continuous closed loop by RK4 (``csrc/loop.c``, ``integrate``).

        Parameters
        ----------
        **fields
            By name: ``rk4``, ``out`` (the generated ``<group>_rk4`` and ``<group>_out``,
            :meth:`name`), ``n_steps``, ``dt`` (s), ``x`` (written in place), ``p``, ``c``,
            ``rec_x``, ``rec_y`` (every step recorded).

        Returns
        -------
        (status, k) : (int, int)
            status 0 ok, 1 non-finite state; k the step reached.

        Raises
        ------
        TypeError
            Naming a missing, unknown or ill-sized field.
        """
        return self._ext.integrate(**fields)
