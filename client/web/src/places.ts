// Named places of the South Pacific (degrees; longitudes west negative).
export interface Place { id: string; name: string; lat: number; lon: number }

export const PLACES: Place[] = [
  { id: 'moorea', name: 'Moorea', lat: -17.53, lon: -149.83 },
  { id: 'papeete', name: 'Tahiti (Papeete)', lat: -17.53, lon: -149.57 },
  { id: 'hiva-oa', name: 'Hiva Oa', lat: -9.8, lon: -139.03 },
  { id: 'nuku-hiva', name: 'Nuku Hiva', lat: -8.91, lon: -140.1 },
  { id: 'rangiroa', name: 'Rangiroa', lat: -14.97, lon: -147.63 },
  { id: 'fakarava', name: 'Fakarava', lat: -16.05, lon: -145.62 },
  { id: 'raiatea', name: 'Raiatea', lat: -16.82, lon: -151.44 },
  { id: 'bora-bora', name: 'Bora Bora', lat: -16.5, lon: -151.74 },
  { id: 'atiu', name: 'Atiu', lat: -19.59, lon: -158.07 },
  { id: 'rarotonga', name: 'Rarotonga', lat: -21.23, lon: -159.78 },
  { id: 'upolu', name: 'Upolu', lat: -13.917, lon: -171.75 },
  { id: 'tongatapu', name: 'Tongatapu', lat: -21.21, lon: -175.15 },
];

export function placeById(id: string): Place | undefined {
  return PLACES.find((p) => p.id === id);
}

export function placeAt(lat: number, lon: number): Place | undefined {
  return PLACES.find((p) => Math.abs(p.lat - lat) < 1e-6 && Math.abs(p.lon - lon) < 1e-6);
}
