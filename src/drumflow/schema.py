"""The columns of the avalanche tables, each defined once: name, dtype, kind, units, meaning, row offset.

An avalanche table has one row per avalanche. Each of its columns is one :class:`Column`
of a :class:`Table` here, and every other place that names the columns reads them from here:
the table a run returns (:func:`drumflow.avalanches.columns`, the spatial drum's table), its
dtypes, the units (:data:`drumflow.io.UNITS`, so the ``units`` of a netCDF variable of a
statistic of it), :data:`drumflow.io.COLUMN_SPECS` and the check of a table's values on
reading (:func:`drumflow.io.check_table_values`).

The compiled kernels write an avalanche as one float64 row of the table's *kernel columns*,
which come first in the table: a kernel column's offset in that row is its position. The
module-level int ``ROW_<NAME>`` (``ROW_TAU_A``) is that offset; every row writer indexes by it
(``rows[i, ROW_TAU_A] = ...``), and numba reads it as a compile-time constant. The columns
after the kernel columns (``chain``) are added in Python.

Two tables:

* :data:`TABLE`, the 0-D table (:func:`drumflow.simulate`): the avalanche's onset, its four
  phase durations, angles, peak velocity and drive, then ``chain``;
* :data:`SPATIAL_TABLE`, the spatial drum's (:func:`drumflow.spatial.simulate_spatial`), which
  extends it: the same kernel columns at the same offsets, then the spatial drum's own
  (duration, onset interface, extent, size), then ``chain``.

The definitions of the phases are in ``docs/model.md``, the spatial columns in
``docs/spatial.md``; adding a column: ``docs/howto/adding-a-column.md``. This module imports
numpy only.

Examples
--------
>>> TABLE.nrow, ROW_TAU_A, TABLE.offset("tau_A"), TABLE["tau_A"].units
(9, 1, 1, 'sqrt(d/g)')
>>> SPATIAL_TABLE.kernel_names[: TABLE.nrow] == TABLE.kernel_names, SPATIAL_TABLE.nrow
(True, 15)
>>> TABLE.names[-1], TABLE["chain"].dtype, SPATIAL_TABLE.int_names
('chain', dtype('int64'), ('j_B', 'j_first', 'j_last', 'n_slipped', 'chain'))
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import numpy as np

__all__ = [
    "Column",
    "Table",
    "TABLE",
    "SPATIAL_TABLE",
    "ALL_COLUMNS",
    "FLOAT",
    "INT",
]

# ----------------------------------------------------------------------------- units and dtypes

#: Units of the model's quantities (``docs/model.md``): time in ``sqrt(d/g)``, the flowing layer's
#: velocity in ``sqrt(d g)``, lengths and heights in ``d``, angles in radians; ``"1"`` for
#: dimensionless numbers (counts, indices).
TIME_UNITS = "sqrt(d/g)"
VELOCITY_UNITS = "sqrt(d g)"
ANGLE_UNITS = "rad"
DRIVE_UNITS = "rad/sqrt(d/g)"
LENGTH_UNITS = "d"

# The dtypes a column may have, the two that the Parquet writer takes (drumflow.io.write_table).
#: The dtype of a float column, and of every value in a kernel row.
FLOAT = np.dtype(np.float64)
#: The dtype of an integer column (an index, a count), converted from the kernel row's float.
INT = np.dtype(np.int64)


@dataclass(frozen=True)
class Column:
    """One column of an avalanche table.

    Parameters
    ----------
    name : str
        The column's name in the table (and in a file's header).
    dtype : numpy.dtype
        :data:`FLOAT` or :data:`INT`. A kernel column is written as float64 and converted
        to its dtype when the table is built.
    kind : str
        What the values are, and so the rule they obey when a table is read
        (:func:`drumflow.io.check_table_values`): ``time`` (finite), ``duration`` (``>= 0``, or
        missing where the phase did not occur), ``angle`` (in ``(0, pi/2)``), ``velocity`` and
        ``drive`` (finite, ``>= 0``), ``index`` and ``count`` (an integer ``>= 0``), ``mass``
        (finite).
    units : str
        Units (``"1"`` for a dimensionless number), as :data:`drumflow.io.UNITS` gives them.
    description : str
        One line: what the column is (the ``long_name`` of :data:`drumflow.io.COLUMN_SPECS`).
    kernel : bool
        Whether the compiled kernels write it (at its offset in the row); ``False`` for a
        column that Python adds (``chain``).
    """

    name: str
    dtype: np.dtype
    kind: str
    units: str
    description: str
    kernel: bool = True


@dataclass(frozen=True)
class Table:
    """The columns of one avalanche table, in order: the kernel columns, then those Python adds.

    Parameters
    ----------
    label : str
        The table, for messages (``"0-D"``, ``"spatial"``).
    columns : tuple of Column
        The columns in the table's order. The kernel columns come first: their offset in a
        kernel row is their position.

    Raises
    ------
    ValueError
        A name given twice, a kernel column after one that Python adds, or a dtype other
        than :data:`FLOAT` or :data:`INT`.
    """

    label: str
    columns: tuple[Column, ...]

    def __post_init__(self) -> None:
        names = [c.name for c in self.columns]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ValueError(f"{self.label} table: column(s) {twice} defined twice")
        for before, col in pairwise(self.columns):
            if col.kernel and not before.kernel:
                raise ValueError(
                    f"{self.label} table: kernel column {col.name!r} after {before.name!r}, which Python adds; "
                    "kernel columns come first (a kernel column's offset is its position)"
                )
        for col in self.columns:
            if col.dtype not in (FLOAT, INT):
                raise ValueError(f"{self.label} table: column {col.name!r} has dtype {col.dtype}; use float64 or int64")

    def __getitem__(self, name: str) -> Column:
        """The column ``name``.

        Parameters
        ----------
        name : str
            A column of the table.

        Returns
        -------
        Column
            Its definition.

        Raises
        ------
        KeyError
            If the table has no such column.
        """
        for col in self.columns:
            if col.name == name:
                return col
        raise KeyError(f"the {self.label} table has no column {name!r}; its columns: {', '.join(self.names)}")

    @property
    def names(self) -> tuple[str, ...]:
        """The names of the columns, in the table's order."""
        return tuple(c.name for c in self.columns)

    @property
    def kernel_names(self) -> tuple[str, ...]:
        """The names of the kernel columns, in the order of a kernel row."""
        return tuple(c.name for c in self.columns if c.kernel)

    @property
    def nrow(self) -> int:
        """The length of a kernel row: the number of kernel columns."""
        return len(self.kernel_names)

    @property
    def int_names(self) -> tuple[str, ...]:
        """The names of the integer (:data:`INT`) columns, in the table's order."""
        return tuple(c.name for c in self.columns if c.dtype == INT)

    @property
    def units(self) -> dict[str, str]:
        """``{column: units}``, in the table's order."""
        return {c.name: c.units for c in self.columns}

    @property
    def specs(self) -> dict[str, tuple[str, str, str]]:
        """``{column: (kind, units, description)}``, in the table's order."""
        return {c.name: (c.kind, c.units, c.description) for c in self.columns}

    def offset(self, name: str) -> int:
        """The offset of the kernel column ``name`` in a kernel row.

        Parameters
        ----------
        name : str
            A kernel column of the table.

        Returns
        -------
        int
            Its position among the kernel columns.

        Raises
        ------
        KeyError
            If ``name`` is not a kernel column of the table.
        """
        kernel = self.kernel_names
        if name not in kernel:
            raise KeyError(f"{name!r} is not a kernel column of the {self.label} table; they are: {', '.join(kernel)}")
        return kernel.index(name)

    def extend(self, label: str, columns: tuple[Column, ...]) -> Table:
        """This table with more kernel columns after its own (and before the columns Python adds).

        Parameters
        ----------
        label : str
            The new table, for messages.
        columns : tuple of Column
            Kernel columns to add.

        Returns
        -------
        Table
            The extended table: this table's kernel columns keep their offsets.
        """
        own = tuple(c for c in self.columns if c.kernel)
        added = tuple(c for c in self.columns if not c.kernel)
        return Table(label, own + tuple(columns) + added)

    def arrays(self, rows, **added) -> dict[str, np.ndarray]:
        """The table's columns, ``{name: values}``, from kernel rows and the columns Python adds.

        Parameters
        ----------
        rows : array_like of float
            Kernel rows, reshaped to ``(n, nrow)`` (the kernel columns, in order).
        **added : array_like
            The values of each column that Python adds (``chain=...``), length ``n``.

        Returns
        -------
        dict of str to numpy.ndarray
            Every column in the table's order, each a contiguous array of its dtype.

        Raises
        ------
        TypeError
            A column that Python adds that is not given, or a keyword that is not one.
        ValueError
            A column that Python adds whose length is not the number of rows.

        Examples
        --------
        >>> cols = TABLE.arrays(np.arange(18.0), chain=[0, 1])
        >>> list(cols) == list(TABLE.names), cols["tau_A"].tolist(), cols["chain"].dtype
        (True, [1.0, 10.0], dtype('int64'))
        """
        rows = np.asarray(rows, dtype=np.float64).reshape(-1, self.nrow)
        extra = {c.name for c in self.columns if not c.kernel}
        if set(added) != extra:
            missing, unknown = sorted(extra - set(added)), sorted(set(added) - extra)
            raise TypeError(
                f"{self.label} table: the columns Python adds are {sorted(extra)}; "
                f"missing {missing}, not columns that Python adds {unknown}"
            )
        out: dict[str, np.ndarray] = {}
        j = 0
        for col in self.columns:
            if col.kernel:
                out[col.name] = rows[:, j].astype(col.dtype)  # a contiguous copy of the strided column
                j += 1
            else:
                values = np.asarray(added[col.name], dtype=col.dtype)
                if values.shape != (len(rows),):
                    raise ValueError(
                        f"{self.label} table: column {col.name!r} has shape {values.shape}, not ({len(rows)},)"
                    )
                out[col.name] = values
        return out


# ----------------------------------------------------------------------------- the 0-D table

#: The avalanche's own columns, the kernel columns of both tables (``docs/model.md``).
_AVALANCHE = (
    Column("t_B", FLOAT, "time", TIME_UNITS, "time of the stick-to-slip transition B that starts the avalanche (within its chain)"),
    Column("tau_A", FLOAT, "duration", TIME_UNITS, "loading time: B minus the previous stop"),
    Column("tau_B", FLOAT, "duration", TIME_UNITS, "C - B: rise to the first maximum of v"),
    Column("tau_C", FLOAT, "duration", TIME_UNITS, "D - C: slow decrease down to the fold v = v_r(theta)"),
    Column("tau_D", FLOAT, "duration", TIME_UNITS, "A - D: final decrease to the stop"),
    Column("theta_B", FLOAT, "angle", ANGLE_UNITS, "surface angle at the onset B"),
    Column("theta_A", FLOAT, "angle", ANGLE_UNITS, "surface angle at the avalanche's stop A"),
    Column("v_peak", FLOAT, "velocity", VELOCITY_UNITS, "largest velocity v of the avalanche"),
    Column("omega_B", FLOAT, "drive", DRIVE_UNITS, "drive omega at B"),
)  # fmt: skip
#: Added by Python: which independent trajectory a row belongs to (rows are ordered by chain, then time).
_CHAIN = Column("chain", INT, "index", "1", "independent trajectory of the avalanche", kernel=False)

#: The 0-D avalanche table (:data:`drumflow.avalanches.COLUMNS`).
TABLE = Table("0-D", _AVALANCHE + (_CHAIN,))

# ----------------------------------------------------------------------------- the spatial table

#: The spatial table: the 0-D table's columns at the same offsets, the spatial drum's own kernel
#: columns after them (``docs/spatial.md``), then ``chain`` (:data:`drumflow.spatial.COLUMNS`).
SPATIAL_TABLE = TABLE.extend(
    "spatial",
    (
        Column("duration", FLOAT, "duration", TIME_UNITS, "A - B: from the first onset until every interface is at rest"),
        Column("j_B", INT, "index", "1", "interface whose onset B starts the avalanche"),
        Column("j_first", INT, "index", "1", "first interface that slid"),
        Column("j_last", INT, "index", "1", "last interface that slid"),
        Column("n_slipped", INT, "count", "1", "number of distinct interfaces that slid"),
        Column("size", FLOAT, "mass", LENGTH_UNITS, "mass carried across interfaces, sum_j int q_j dt (height units)"),
    ),
)  # fmt: skip

#: Every column of the tables, the 0-D table's first. The spatial table shares the 0-D table's
#: columns (:meth:`Table.extend`), so a name means one column, with one kind and one unit.
ALL_COLUMNS: tuple[Column, ...] = TABLE.columns + tuple(c for c in SPATIAL_TABLE.columns if c.name not in TABLE.names)

# ----------------------------------------------------------------------------- the kernel row offsets
# Module-level ints, so that a numba kernel reads them as compile-time constants. Numba's cache
# does not notice a change here: after one, remove the __pycache__ folders under src/drumflow.
ROW_T_B = TABLE.offset("t_B")
ROW_TAU_A = TABLE.offset("tau_A")
ROW_TAU_B = TABLE.offset("tau_B")
ROW_TAU_C = TABLE.offset("tau_C")
ROW_TAU_D = TABLE.offset("tau_D")
ROW_THETA_B = TABLE.offset("theta_B")
ROW_THETA_A = TABLE.offset("theta_A")
ROW_V_PEAK = TABLE.offset("v_peak")
ROW_OMEGA_B = TABLE.offset("omega_B")
#: The length of a 0-D kernel row.
NROW = TABLE.nrow

ROW_DURATION = SPATIAL_TABLE.offset("duration")
ROW_J_B = SPATIAL_TABLE.offset("j_B")
ROW_J_FIRST = SPATIAL_TABLE.offset("j_first")
ROW_J_LAST = SPATIAL_TABLE.offset("j_last")
ROW_N_SLIPPED = SPATIAL_TABLE.offset("n_slipped")
ROW_SIZE = SPATIAL_TABLE.offset("size")
#: The length of a spatial kernel row.
SPATIAL_NROW = SPATIAL_TABLE.nrow
